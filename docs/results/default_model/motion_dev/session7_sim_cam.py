# Scratch (session 7): rendered synthetic episodes with their true head sway; shifts measured at three sizes.
# Run per 6-episode chunk: python sim_cam.py 60 77 out_LO.npz LO LO+6 (memory grows per episode in one process).
import numpy as np, torch, cv2, time, sys, resource
from dtwm_data.synth import SynthConfig, plan_corpus, simulate_episode
from dtwm_model.motion import grey, phase_shifts
torch.set_num_threads(1)
P,n=48,36
sizes=[(96,128),(120,160),(240,320)]
cfg=SynthConfig(episodes=int(sys.argv[1]), seed=int(sys.argv[2]), frames=(300,300))
out={hw:[] for hw in sizes}; truth=[]; eid=[]; t0=time.time()
lo,hi=int(sys.argv[4]),int(sys.argv[5])
for e,plan in list(enumerate(plan_corpus(cfg)))[lo:hi]:
    c=simulate_episode(plan,cfg); r=c.renderer(); T=plan.num_frames
    G={hw:[] for hw in sizes}
    for t in range(T):
        f=cv2.cvtColor(r.frame(t),cv2.COLOR_BGR2RGB)
        for hw in sizes:
            s=cv2.resize(f,(hw[1],hw[0]),interpolation=cv2.INTER_AREA)
            G[hw].append(torch.from_numpy(s).float().div(127.5).sub(1).permute(2,0,1)[:,None])
    G={hw:grey(torch.cat(v,1)) for hw,v in G.items()}
    for k in range(P,T-n,6):
        oth=[j for j in range(k-P,k+n+1) if j!=k]
        tr=np.stack([(c.sway[oth,1]-c.sway[k,1])/480,(c.sway[oth,0]-c.sway[k,0])/640],-1)
        truth.append(tr); eid.append(e)
        for hw in sizes: out[hw].append(phase_shifts(G[hw][k-P:k+n+1],P,[j-(k-P) for j in oth]).numpy())
    print(e, round(time.time()-t0), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss//1000, 'MB', flush=True)
np.savez(sys.argv[3],truth=np.array(truth),eid=np.array(eid),**{f'm{hw[0]}':np.array(out[hw]) for hw in sizes})

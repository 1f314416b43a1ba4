# Scratch (session 7): the bundled camera forecast against the true sway, with and without the window context (python cam_diag.py SEED EPISODES).
import sys, numpy as np, torch, cv2
from dtwm_data.synth import SynthConfig, plan_corpus, simulate_episode
from dtwm_data.observed_window import ObservedWindow
from dtwm_model.predictor import Predictor
from dtwm_model.motion import camera_forecast
torch.set_num_threads(2)
p = Predictor.from_checkpoint(None); L=p.motion_layer
cfg=SynthConfig(episodes=int(sys.argv[2]), seed=int(sys.argv[1]), frames=(400,400))
err={'ctx':[], 'noctx':[], 'held':[]}; used={'ctx':[], 'noctx':[]}
for plan in plan_corpus(cfg):
    c=simulate_episode(plan,cfg); r=c.renderer(); T=plan.num_frames
    fr=np.stack([cv2.cvtColor(r.frame(t),cv2.COLOR_BGR2RGB) for t in range(T)])
    for K in range(60, T-37, 12):
        sl=slice(K-12,K+1)
        true=np.stack([(c.sway[K+1:K+37,1]-c.sway[K,1])/480,(c.sway[K+1:K+37,0]-c.sway[K,0])/640],-1)
        err['held'].append((true**2).mean())
        for v in ('ctx','noctx'):
            w=ObservedWindow(frames=fr[sl], pressure=np.zeros((13,2,21,21),np.float32), pressure_missing=np.zeros((13,2),bool),
                joints=np.full((13,2,21,3),np.nan,np.float32), joints_valid=np.zeros((13,2),bool), joints_missing=np.zeros((13,2),bool),
                stamps=np.arange(13)/30.0, period=1/30.0, context=fr[K-12-36:K-12] if v=='ctx' else None)
            past=p._past_shifts(w,12,(96,128)); f=camera_forecast(L,past)
            used[v].append(0 if f is None else len(past))
            pred=np.zeros((36,2)) if f is None else f[0].numpy()
            err[v].append(((pred-true)**2).mean())
for v in ('ctx','noctx'):
    e=np.array(err[v]); h=np.array(err['held'])
    print(v,'removed',round(1-e.mean()/h.mean(),3),'median ratio',round(float(np.median(e/np.maximum(h,1e-12))),3),'maps used',np.unique(used[v],return_counts=True))

# Scratch (session 7): linear forecasts of the measured shifts, scored against the true sway (python sim_an.py all.npz TRAIN_EPISODES).
import numpy as np, sys
d=np.load(sys.argv[1]); E=d['eid']; TR=d['truth']; P=48
tr=E<int(sys.argv[2]); te=~tr
def rows(A,m,p):
    x=A[m][:,P-p:P,:]; y=A[m][:,P:,:]
    return np.concatenate([x[...,0],x[...,1]]), np.concatenate([y[...,0],y[...,1]])
for name in ['truth']+[f for f in d.files if f.startswith('m')]:
    A=TR if name=='truth' else d[name]
    err=np.sqrt(((A-TR)*[480,640])**2).mean() if name!='truth' else 0
    bad=(np.abs(A).max((1,2))>0.03).mean()
    ok=np.abs(A).max((1,2))<=0.03
    res=[]
    for p in (12,24,36,48):
        x,y=rows(A,tr&ok,p); sc=np.mean(x**2)
        w=np.linalg.solve(x.T@x+1e-3*sc*len(x)*np.eye(p),x.T@y)
        xt,_=rows(A,te&ok,p); _,yt=rows(TR,te&ok,p)
        res.append(f"p{p} {1-((xt@w-yt)**2).mean()/(yt**2).mean():.3f}")
    print(name,f"meas rms err {err:.2f}px bad {bad:.3f}", ' '.join(res))

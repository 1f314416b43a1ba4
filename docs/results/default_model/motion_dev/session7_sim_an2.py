# Scratch (session 7): as session7_sim_an.py, with lone outliers repaired by a 5-frame running median.
import numpy as np, sys
from scipy.ndimage import median_filter
d=np.load(sys.argv[1]); E=d['eid']; TR=d['truth']; P=48; ntr=int(sys.argv[2])
def repair(A, thr):
    # A (N, 84, 2) shifts rel K excluding K itself; insert 0 at K to make a series
    S=np.concatenate([A[:,:P],np.zeros((len(A),1,2)),A[:,P:]],1)
    M=median_filter(S,size=(1,5,1),mode='nearest')
    bad=np.abs(S-M)>thr
    S=np.where(bad,M,S)
    S[:,P]=0
    return np.delete(S,P,1), bad.mean()
def rows(A,m,p):
    x=A[m][:,P-p:P,:]; y=A[m][:,P:,:]
    return np.concatenate([x[...,0],x[...,1]]), np.concatenate([y[...,0],y[...,1]])
tr=E<ntr; te=~tr
for name in [f for f in d.files if f.startswith('m')]:
  for thr in (None, 2/640, 1/640):
    A=d[name]; frac=0
    if thr: A,frac=repair(A,thr)
    ok=np.abs(A).max((1,2))<=0.03
    res=[]
    for p in (12,48):
        x,y=rows(A,tr&ok,p); sc=np.mean(x**2)
        w=np.linalg.solve(x.T@x+1e-3*sc*len(x)*np.eye(p),x.T@y)
        xt,_=rows(A,te&ok,p); _,yt=rows(TR,te&ok,p)
        res.append(f"p{p} {1-((xt@w-yt)**2).mean()/(yt**2).mean():.3f}")
    err=np.abs((A-TR)*[480,640]).max(-1)
    print(name,thr and round(thr*640,1),f"repaired {frac:.3f} bad {1-ok.mean():.3f} share>2px {(err>2).mean():.4f}",' '.join(res))

# Scratch (session 7): the motion layer at 96x128 on rendered episodes, windows with context, variants of blend/blur/context (python oo2.py SEED EPISODES).
import sys, numpy as np, torch, cv2, dataclasses, copy
sys.path.insert(0, "benchmarks")
from default_vs_trivial import score, comparison
from dtwm_data.synth import SynthConfig, plan_corpus, simulate_episode
from dtwm_data.observed_window import ObservedWindow
from dtwm_eval.metrics import resize_frames
from dtwm_model.inputs import frames_to_tensor, to_uint8
from dtwm_model.predictor import Predictor
torch.set_num_threads(2)
seed=int(sys.argv[1]); neps=int(sys.argv[2])
V={"bundled":{}, "noctx":{"__noctx":1}, "blend0":{"model_blend":0.0}, "blur0":{"camera_blur":0.0}, "blend0_blur0":{"model_blend":0.0,"camera_blur":0.0},"blend0.25":{"model_blend":0.25}}
p = Predictor.from_checkpoint(None); base=p.motion_layer
cfg=SynthConfig(episodes=neps, seed=seed, frames=(400,400))
rows={v:[] for v in V}
Z=np.zeros((36,2,2),np.float32); O=np.zeros((36,2),bool); z2=np.zeros((2,2),np.float32); o2=np.zeros(2,bool)
for plan in plan_corpus(cfg):
    c=simulate_episode(plan,cfg); r=c.renderer(); T=plan.num_frames
    fr=np.stack([cv2.cvtColor(r.frame(t),cv2.COLOR_BGR2RGB) for t in range(T)])
    gt=np.stack([cv2.resize(f,(432,320),interpolation=cv2.INTER_AREA) for f in fr])
    joints=c.wilor.astype(np.float32); valid=~c.missing
    for K in range(60, T-37, 36):
        sl=slice(K-12,K+1)
        w=ObservedWindow(frames=fr[sl], pressure=np.stack([c.grids[h][sl] for h in ("left","right")],1).astype(np.float32),
            pressure_missing=np.zeros((13,2),bool), joints=np.where(valid[sl][...,None,None], joints[sl], np.nan).astype(np.float32),
            joints_valid=valid[sl], joints_missing=np.zeros((13,2),bool), stamps=np.arange(13)/30.0, period=1/30.0, context=fr[K-48:K-12])
        p.use_motion=False; p.motion_layer=base
        mf=torch.from_numpy(p.predict(w,12).frames).float().div(127.5).sub(1).permute(3,0,1,2)
        held=to_uint8(frames_to_tensor(fr[K][None], mf.shape[-2:])); hu=np.repeat(resize_frames(held,(320,432)),36,0)
        for v,kw in V.items():
            kw=dict(kw); noctx=kw.pop("__noctx",0)
            layer=copy.deepcopy(base); layer.cfg=dataclasses.replace(layer.cfg,**kw); layer.hands.cfg=layer.cfg
            p.motion_layer=layer; p.use_motion=True
            w.context=None if noctx else fr[K-48:K-12]
            out=p.motion_frames(w,12,mf)
            pred=((out.permute(1,2,3,0)+1)*127.5).round().clamp(0,255).byte().numpy()
            pu=resize_frames(pred,(320,432))
            rows[v].append({"clip_id":f"{plan.index}_{K}","model":score(pu,gt[K+1:K+37],Z,O,z2,o2),"trivial":score(hu,gt[K+1:K+37],Z,O,z2,o2)})
    print('episode',plan.index,flush=True)
for v in V:
    t=comparison(rows[v])
    print(f"{v:14s}",len(rows[v]),"  ".join(f"{m} {t[m]['margin']:+.4f} [{t[m]['low']:+.4f},{t[m]['high']:+.4f}]" for m in ("psnr","ssim","mse")),flush=True)

"""Scratch: dev clips at the node's 96x128 with the camera's past shifts measured at a larger size."""
from pathlib import Path
import numpy as np, torch
# the sibling script's clip cache and run(), without its own variant loop
exec(Path(__file__).with_name("dev_node_size.py").read_text().split("V = {")[0])
from dtwm_model import predictor as P
from dtwm_model.motion import grey, phase_shifts
orig = P.Predictor._motion_forecast
def measured_at(mhw):
    def f(self, window, k, hw):
        video, masks, hands, camera, spread = orig(self, window, k, hw)
        cfg = self.motion_layer.cfg
        big = P.frames_to_tensor(np.asarray(window.frames)[: k + 1], mhw)
        past = phase_shifts(grey(big), k, range(k - cfg.camera_past, k))
        if float(past.abs().max()) <= cfg.camera_max_shift:
            camera, spread = self.motion_layer.camera(past), self.motion_layer.camera.spread
        else:
            camera, spread = torch.zeros_like(camera), torch.zeros_like(spread)
        return video, masks, hands, camera, spread
    return f
with torch.no_grad():
    run("bundled")
    for mhw in ((192, 256), (320, 432)):
        P.Predictor._motion_forecast = measured_at(mhw)
        run(f"measured at {mhw[0]}x{mhw[1]}")

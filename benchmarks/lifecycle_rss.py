"""Resident memory of the predictor through its lifecycle: does cleanup free the model?

    python benchmarks/lifecycle_rss.py [--cycles 3] [--checkpoint DIR] [--device cpu]

Builds the predictor node in this process with ``autostart:=false`` and drives it through
configure -> activate -> deactivate -> cleanup ``--cycles`` times (the transitions the
``~/change_state`` service runs), printing VmRSS after each step. The baseline is the process
with torch and the model code (diffusers, transformers, peft) already imported -- a cleanup
cannot unload a Python module, and the import alone is printed first -- so "vs base" is what
the checkpoint itself costs; its parameter and buffer bytes are printed beside it. A weak
reference to the predictor object shows whether anything still holds it after cleanup.

The model is loaded in this process (``model_process:=false``): that is the case where a cleanup
has something to give back. With the default, cleanup ends the model process
(``tests/dtwm_ros/test_model_process.py``).
"""

from __future__ import annotations

import argparse
import gc
import os
import time
import weakref


def _weight_mib(predictor) -> float:
    modules = [predictor.model, predictor.codec, getattr(predictor.text, "encoder", None)]
    tensors = [t for m in modules if m is not None for t in (*m.parameters(), *m.buffers())]
    return sum(t.numel() * t.element_size() for t in tensors) / 2**20


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cycles", type=int, default=3)
    ap.add_argument("--checkpoint", default="", help="checkpoint folder (default: bundled)")
    ap.add_argument("--device", default="cpu")
    args = ap.parse_args(argv)
    os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))

    import rclpy
    import torch  # noqa: F401 - the baseline includes torch

    from dtwm_ros.wiring import rss_mib  # the node's own reading (the baseline includes wiring)

    before_code = rss_mib()
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.parameter import Parameter

    import dtwm_model.inference.predictor  # noqa: F401 - and the model code the first configure imports
    from dtwm_ros.predictor_node import PredictorNode
    from dtwm_ros.spin import BackgroundSpin

    rclpy.init()
    node = PredictorNode(parameter_overrides=[
        Parameter("autostart", value=False), Parameter("checkpoint", value=args.checkpoint),
        Parameter("device", value=args.device), Parameter("model_process", value=False)])
    ex = MultiThreadedExecutor(num_threads=4)
    ex.add_node(node)
    spinner = BackgroundSpin(ex)
    gc.collect()
    base = rss_mib()
    print(f"importing the model code (diffusers, transformers, peft): "
          f"+{rss_mib() - before_code:.1f} MiB, not counted below")
    print(f"{'step':<40}{'RSS MiB':>10}{'vs base':>10}")
    print(f"{'unconfigured (base)':<40}{base:>10.1f}{0.0:>10.1f}")
    rows = []
    try:
        for cycle in range(1, args.cycles + 1):
            for step in ("configure", "activate", "deactivate", "cleanup"):
                t0 = time.perf_counter()
                ret = getattr(node, f"trigger_{step}")()
                took = time.perf_counter() - t0
                if step == "configure":
                    ref = weakref.ref(node.loop.bundle.predictor)
                    weights = _weight_mib(node.loop.bundle.predictor)
                gc.collect()
                now = rss_mib()
                rows.append((cycle, step, now))
                print(f"{f'cycle {cycle} {step} ({ret.name}, {took:.1f} s)':<40}{now:>10.1f}"
                      f"{now - base:>10.1f}")
            print(f"  parameters + buffers {weights:.1f} MiB; predictor object alive after "
                  f"cleanup: {ref() is not None}")
    finally:
        spinner.stop()
        node.destroy_node()
        rclpy.try_shutdown()
    loaded = [r for c, s, r in rows if s == "configure"]
    freed = [r for c, s, r in rows if s == "cleanup"]
    print(f"model resident (configure - base), per cycle: "
          f"{', '.join(f'{x - base:.1f}' for x in loaded)} MiB")
    print(f"left after cleanup (cleanup - base), per cycle: "
          f"{', '.join(f'{x - base:.1f}' for x in freed)} MiB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

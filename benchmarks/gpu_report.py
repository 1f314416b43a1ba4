"""The Markdown table of ``gpu_check``'s JSON: one row per timed measurement.

A measurement is any dict of a section's result that holds ``seconds``; sections that failed
or were skipped, and SDPA backends that are unavailable, get a row with the reason.
"""

from __future__ import annotations

from pathlib import Path

HEADER = ("| section | measurement | seconds | TFLOP | floor ms | measured / floor | peak GiB | note |\n"
          "|---|---|---|---|---|---|---|---|\n")


def _num(v, fmt: str) -> str:
    return "" if v is None else format(v, fmt)


def _note(m: dict) -> str:
    bits = []
    if "compile_seconds" in m:
        bits.append(f"compile {m['compile_seconds']:.1f} s (first call {m['first_call_seconds']:.1f} s)")
    if "max_abs_diff_vs_naive" in m:
        bits.append(f"max diff vs naive {m['max_abs_diff_vs_naive']:.2e}")
    if "model_calls" in m:
        bits.append(f"{m['model_calls']} model calls")
    if "stages" in m:
        bits.append(", ".join(f"{k} {v:.3f}" for k, v in m["stages"].items()
                              if k != "model_calls" and isinstance(v, float)))
    if "parameters" in m:
        bits.append(f"{m['parameters']:,} parameters, {m['tokens']} tokens")
    bits.append(f"median of {m['repeats']}") if "repeats" in m else None
    return "; ".join(bits)


def _rows(section: str, result, peak) -> list[str]:
    rows = []
    items = [("", result)] if "seconds" in result else list(result.items())
    for name, m in items:
        if not isinstance(m, dict):
            continue
        if "seconds" not in m:
            why = m.get("error") or m.get("skipped")
            if why:
                rows.append(f"| {section} | {name} | | | | | | {why} |")
            continue
        tflop = m.get("flops") / 1e12 if m.get("flops") else None
        rows.append(f"| {section} | {name or section} | {m['seconds']:.4f} | {_num(tflop, '.4g')} | "
                    f"{_num(m.get('floor_ms'), '.2f')} | {_num(m.get('measured_over_floor'), '.1f')} | "
                    f"{_num(peak, '.2f')} | {_note(m)} |")
    return rows


def write_markdown(doc: dict, path: Path) -> None:
    meta = doc["meta"]
    env = meta["env"]
    lines = [f"# gpu_check ({'full size' if meta.get('full_size') else 'REDUCED size'})", "",
             f"{env.get('device_name', env['device'])}; torch {env['torch']} (CUDA {env['cuda']}), "
             f"diffusers {env['diffusers']}; started {env['started_utc']}; floor at "
             f"{meta['peak_tflops']:g} TFLOP/s dense; peak memory "
             f"{_num(meta.get('peak_memory_gib'), '.2f') or 'n/a'} GiB.", "", HEADER.rstrip("\n")]
    for section, entry in doc["sections"].items():
        if entry["status"] != "ok":
            why = entry.get("error") or entry.get("reason") or "partial results in the rows below"
            lines.append(f"| {section} | | | | | | | {entry['status']}: {why} |")
            if entry.get("partial"):  # a section cut short keeps the rows it measured
                lines += _rows(section, entry["partial"], entry.get("peak_memory_gib"))
            continue
        lines += _rows(section, entry["result"], entry.get("peak_memory_gib"))
    Path(path).write_text("\n".join(lines) + "\n")

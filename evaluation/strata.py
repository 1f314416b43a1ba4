"""Touch-relevant strata of clips, from each clip's own glove readings.

The paper's argument is that touch foresees contact events the frames do not show: a hand whose
force decays or rises is more likely to let go within the next chunk (section "What information
in touch matters?"). So a touch benefit must show where such an event happens soon after the
observation, and need not show where nothing happens. Strata, per clip:

* ``touch_relevant``: a hand in contact at frame K = 12 releases (is out of contact at some frame)
  or slips (stays in contact but its force falls below half its frame-12 force) in chunk 1
  (frames 13-28) or chunk 2 (29-44);
* ``nothing_happens``: neither hand changes its contact state at any predicted frame (13-48) and
  no hand slips;
* ``other``: the rest (grasp onsets, or a release only in the last frames 45-48).

Contact and force are ``dtwm_data.channels.pressure_contact``'s (the paper's contact appendix),
the chunks ``dtwm_data.contact_stats.CHUNKS``. Everything comes from the recorded pressure grids
of the clip, nothing from a generator's internals, so the strata are the same on the real corpus.
They use the ground-truth future: they say where a gap comes from, not something a model could
condition on.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from dtwm_data import keys
from dtwm_data.contact_stats import CHUNKS, FORCE_CHANGE, LAST_OBS

STRATA = ("touch_relevant", "nothing_happens", "other")
LABELS = {"touch_relevant": "release or slip in chunk 1 or 2",
          "nothing_happens": "no contact change, no slip", "other": "other (onsets, late releases)"}
EVENT_COLUMNS = ("release_chunk1", "release_chunk2", "slip_chunk1", "slip_chunk2", "contact_change",
                 "slip_window")
SLIP_FORCE_SHARE = 1.0 - FORCE_CHANGE[1]  # force below half of its frame-12 value


def clip_events(in_contact: np.ndarray, force: np.ndarray, k: int = LAST_OBS) -> dict[str, bool]:
    """Events of one clip from its (F, 2) per-frame contact and force (F >= 49)."""
    c, f = np.asarray(in_contact, dtype=bool), np.asarray(force, dtype=np.float64)
    held = c[k]  # (2,)
    out = {}
    for chunk, (a, b) in CHUNKS.items():
        out[f"release_chunk{chunk}"] = bool((held & (~c[a:b]).any(axis=0)).any())
        weak = (f[a:b] < SLIP_FORCE_SHARE * f[k][None]).any(axis=0)
        out[f"slip_chunk{chunk}"] = bool((held & c[a:b].all(axis=0) & weak).any())
    window = slice(k + 1, None)
    slip_window = held & c[window].all(axis=0) & (f[window] < SLIP_FORCE_SHARE * f[k][None]).any(axis=0)
    out["contact_change"] = bool((c[window] != held[None]).any())
    out["slip_window"] = bool(slip_window.any())  # frames 13-48
    return out


def stratum_of(events: Mapping[str, bool]) -> str:
    if any(events[c] for c in EVENT_COLUMNS[:4]):
        return "touch_relevant"
    if not events["contact_change"] and not events["slip_window"]:
        return "nothing_happens"
    return "other"


def pressure_strata(pressure: np.ndarray) -> dict:
    """(F, 2, 21, 21) pressure grids of one clip -> its events and ``stratum``."""
    from dtwm_data.channels import pressure_contact

    hc = pressure_contact(np.asarray(pressure, dtype=np.float64))
    ev = clip_events(hc.in_contact, hc.force)
    return {**ev, "stratum": stratum_of(ev)}


def clip_cache_strata(clips_root: str | Path, clip_ids: Iterable[str]) -> dict[str, dict]:
    """clip id -> events and stratum, read from a clip cache's pressure arrays (absent ids skipped)."""
    from dtwm_data.clips import ClipStore

    store = ClipStore(Path(clips_root))
    out = {}
    for cid in clip_ids:
        if cid in store:
            p = store.arrays(cid, [keys.CLIP_KEY_PRESSURE])[keys.CLIP_KEY_PRESSURE]  # (49, 2, 21, 21)
            out[cid] = pressure_strata(p)
    return out


def write_strata(path: str | Path, strata: Mapping[str, dict]) -> Path:
    """``strata.csv``: clip_id, stratum and the events, one row per clip (sorted)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["clip_id", "stratum", *EVENT_COLUMNS])
        for cid in sorted(strata):
            r = strata[cid]
            w.writerow([cid, r["stratum"], *(int(bool(r[c])) for c in EVENT_COLUMNS)])
    return path


def read_strata(path: str | Path) -> dict[str, str]:
    """clip id -> stratum from a ``strata.csv``; an unknown stratum is an error naming the file."""
    path = Path(path)
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        if not {"clip_id", "stratum"} <= set(reader.fieldnames or []):
            raise ValueError(f"{path}: not a strata file (needs columns clip_id, stratum)")
        out = {}
        for line, row in enumerate(reader, start=2):
            if row["stratum"] not in STRATA:
                raise ValueError(f"{path}, line {line}: unknown stratum {row['stratum']!r} "
                                 f"(one of {STRATA})")
            out[row["clip_id"]] = row["stratum"]
    return out


def write_split_lists(folder: str | Path, strata: Mapping[str, str]) -> dict[str, Path]:
    """One plain clip list per stratum (``<folder>/<stratum>.txt``), for ``dtwm tables --split-list``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    for name in STRATA:
        ids = sorted(c for c, s in strata.items() if s == name)
        out[name] = folder / f"{name}.txt"
        out[name].write_text("".join(f"{c}\n" for c in ids))
    return out

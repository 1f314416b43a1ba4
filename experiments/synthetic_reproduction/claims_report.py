"""Markdown and JSON of a claims analysis (:func:`dtwm_eval.claims.analyse`)."""

from __future__ import annotations

import dataclasses

import numpy as np

from dtwm_eval.claims import ALL, Claim
from dtwm_eval.strata import LABELS as STRATUM_LABELS

VERDICT_NOTE = (
    "Verdicts are relative to the paper's direction: *agrees with the paper* = the 95% interval "
    "excludes 0 on the paper's side; *paper's sign, interval includes 0* = the data cannot tell; "
    "*opposite sign, interval includes 0*; *contradicts the paper* = the interval excludes 0 on the "
    "other side. Claims marked † are our test of what the paper's argument implies; the paper does "
    "not measure them.")


def fmt(v, digits: int = 4) -> str:
    """Signed fixed point; values too small for ``digits`` in scientific notation."""
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "n/a"
    if not isinstance(v, (float, np.floating)):
        return str(v)
    return f"{v:+.2e}" if 0 < abs(v) < 0.5 * 10.0 ** -digits else f"{v:+.{digits}f}"


def _subset_label(name: str) -> str:
    return name if name == ALL else f"{name}: {STRATUM_LABELS.get(name, name)}"


def _cells(r: dict) -> list[str]:
    if "diff" not in r:
        return ["", "", "", "", "", "", r["verdict"]]
    ci = f"{fmt(r['diff'])} [{fmt(r['low'])}, {fmt(r['high'])}]"
    metric = r["metric"] if r.get("metric_b", r["metric"]) == r["metric"] else f"{r['metric']} vs {r['metric_b']}"
    return [metric, ", ".join(r["runs"]) or "all", fmt(r["mean_a"]), fmt(r["mean_b"]), ci, str(r["n"]),
            r["verdict"]]


def _claim_rows(entry: dict, labels: dict) -> list[str]:
    c: Claim = entry["claim"]
    mark = " †" if c.basis == "argument" else ""
    lines = []
    for i, r in enumerate(entry["results"]):
        head = (f"{c.text}{mark}: **{c.direction(labels)}**", f"{c.section}: “{c.quote}”") if i == 0 \
            else ("″", "″")
        lines.append("| " + " | ".join([*head, _subset_label(r["subset"]), *_cells(r)]) + " |")
    return lines


HEADER = ("| claim: paper's direction | the paper's sentence (section) | clips | metric | runs | A | B "
          "| A − B [95% CI] | n | verdict |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")


def claims_markdown(result: dict, labels: dict | None = None) -> list[str]:
    """One table per claim group, then the DTWM - control difference per stratum."""
    labels = labels or {}
    lines = []
    for group, entries in result["groups"].items():
        lines += ["", f"### {group}", "", *HEADER]
        for e in entries:
            lines += _claim_rows(e, labels)
    lines += ["", VERDICT_NOTE]
    hz = [r for e in result["groups"].get("The gap grows over the horizon", ()) for r in e["results"]
          if "ratio" in r]
    for r in hz:
        lines += ["", f"Horizon ({r['subset']}): the per-frame gap in DTWM's favour is {fmt(r['mean_b'])} "
                  f"within the first chunk (predicted frames 1-16) and {fmt(r['mean_a'])} after it "
                  f"(17-36); ratio {r['ratio']:.2f} (the paper: about 4 on held-out episodes)."]
    if result.get("strata_gap"):
        lines += ["", "### DTWM − control per stratum", "",
                  "Strata from each clip's own glove readings (`dtwm_eval.strata`; counts: " +
                  ", ".join(f"{k} {v}" for k, v in result["strata_counts"].items()) + ").", "",
                  "| claim | stratum | metric | runs | DTWM or A | control or B | A − B [95% CI] | n | verdict |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        for e in result["strata_gap"]:
            for r in e["results"]:
                lines.append("| " + " | ".join([e["claim"].text, _subset_label(r["subset"]), *_cells(r)]) + " |")
    return lines


def claims_json(result: dict) -> dict:
    """``result`` with each Claim as a plain dict (its quote and section included)."""
    def entry(e):
        return {**dataclasses.asdict(e["claim"]), "paper_direction": e["claim"].direction(),
                "results": e["results"]}

    out = {k: v for k, v in result.items() if k not in ("groups", "strata_gap")}
    out["groups"] = {g: [entry(e) for e in es] for g, es in result["groups"].items()}
    if "strata_gap" in result:
        out["strata_gap"] = [entry(e) for e in result["strata_gap"]]
    return out

"""Write every table (Markdown + LaTeX) and figure (PNG) of a set of score files."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from . import tables, tables_quality
from .scores import ScoreTable
from .table_render import Table, to_latex, to_markdown
from .tables import Context, TableSkipped, TableSpec

# output name -> table builders, in the order of the paper's appendix
TABLE_GROUPS: dict[str, tuple[Callable[[Context], Table], ...]] = {
    "comparison": (tables.comparison_table, tables.difference_table),
    "tactile_input": (tables.ablation_table,),
    "main_runs": (tables.main_runs_table,),
    "per_run": (tables.per_run_table,),
    "horizon": (tables.horizon_table,),
    "hand_behaviour": (tables_quality.hand_table, tables_quality.radar_table),
    "sanity": (tables_quality.sanity_table, tables_quality.probe_table, tables_quality.sharpness_table),
}


@dataclass
class Report:
    written: list[Path] = field(default_factory=list)
    skipped: dict[str, str] = field(default_factory=dict)
    """Table or figure name -> why it was not made."""


def write_report(scores: ScoreTable, spec: TableSpec, out: str | Path, figures: bool = True) -> Report:
    """Write ``<out>/<group>.md`` and ``.tex`` per table group, ``<out>/tables.md`` with all
    Markdown tables, and the figures ``horizon.png`` and ``radar.png``."""
    from . import figures as figs  # matplotlib only when figures are made

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ctx = Context(scores, spec)
    report = Report()
    every_md = []
    for name, builders in TABLE_GROUPS.items():
        made = []
        for build in builders:
            try:
                made.append(build(ctx))
            except TableSkipped as e:
                report.skipped[build.__name__] = str(e)
        if not made:
            continue
        md = "\n".join(to_markdown(t) for t in made)
        (out / f"{name}.md").write_text(md)
        (out / f"{name}.tex").write_text("\n".join(to_latex(t) for t in made))
        report.written += [out / f"{name}.md", out / f"{name}.tex"]
        every_md.append(f"## {name}\n\n{md}")
    (out / "tables.md").write_text("\n".join(every_md) if every_md else "No table could be made.\n")
    report.written.append(out / "tables.md")
    if figures:
        for name, draw in (("horizon", figs.horizon_figure), ("radar", figs.radar_figure)):
            try:
                report.written.append(draw(ctx, out / f"{name}.png"))
            except (TableSkipped, ValueError, IndexError) as e:
                report.skipped[f"{name}.png"] = str(e) or type(e).__name__
    return report

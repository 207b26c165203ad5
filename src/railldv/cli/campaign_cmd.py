"""``railldv campaign``: at which speed, and with how many runs, are defects found?"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from railldv.cli._common import ConfigOption, SetOption, console, resolve_config
from railldv.config import PROCESS_PRESET


def campaign(
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")],
    config: ConfigOption = PROCESS_PRESET,
    overrides: SetOption = None,
    speeds: Annotated[str, typer.Option(
        help="Speeds in km/h: start:stop:step or a list (10,20,30).")] = "10,20,30",
    runs: Annotated[int, typer.Option(help="Runs over the line at each speed.")] = 2,
    sleepers: Annotated[int, typer.Option(help="Sleepers of the simulated line.")] = 200,
    defects_per_kind: Annotated[int, typer.Option(
        "--defects-per-kind", help="Injected defects of each kind.")] = 5,
    kinds: Annotated[str, typer.Option(
        help="Defect kinds, comma-separated.")] = "void,soft_pad,missing_pad,stiff_pad,"
                                                 "degraded_ballast",
    seed: Annotated[int, typer.Option(help="Seed of the line (supports, defects).")] = 100,
    work: Annotated[Path | None, typer.Option(
        help="Cache of simulations and processed runs (default OUT/work); reruns reuse "
             "it.")] = None,
) -> None:
    """Simulated lines with injected defects: ROC AUC and recall against speed and runs.

    The line (support scatter, irregularity, defects) is simulated at each speed, recorded
    --runs times (speckle noise, LDV body vibration, camera clocks), processed as railldv
    process does and assessed as railldv assess does, beside the naive band-RMS z-score.
    Writes detection.csv, false_flags.csv, campaign.png and report.html into OUT.
    """
    from pydantic import ValidationError

    from railldv.condition.campaign import run_campaign
    from railldv.condition.settings import CampaignSettings
    from railldv.errors import InvalidParameterError, format_validation_error
    from railldv.report.campaign import best_setting, write_campaign
    from railldv.studies.settings import parse_speeds

    cfg = resolve_config(config, overrides)
    try:
        settings = CampaignSettings(
            speeds_kmh=parse_speeds(speeds), n_runs=runs, n_sleepers=sleepers,
            defects_per_kind=defects_per_kind,
            kinds=tuple(k.strip() for k in kinds.split(",") if k.strip()), line_seed=seed)
    except ValidationError as exc:
        raise InvalidParameterError(format_validation_error(exc, "invalid campaign settings"))\
            from None
    settings.check_kinds()
    console.print(f"campaign: {settings.n_sleepers} sleepers, "
                  f"{len(settings.kinds) * settings.defects_per_kind} defects, "
                  f"{len(settings.speeds_kmh)} speed(s) x {settings.n_runs} run(s)")
    result = run_campaign(cfg, settings, work or out / "work",
                          progress=lambda text: console.print(f"  {text}", highlight=False))
    files = write_campaign(result, cfg, out)
    for kind in settings.kinds:
        best = best_setting(result, kind)
        if best is not None:
            console.print(f"{kind:>18}: best at {best[0]:g} km/h, {best[1]} run(s): AUC "
                          f"{best[2]:.2f}, top-k recall {best[3]:.2f}", highlight=False)
    console.print(f"report: {files['report']}", highlight=False)

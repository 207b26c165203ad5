"""The ``railldv`` command line.

Each command lives in its own module; this one builds the app and turns
railldv errors into one clear line and exit code 2 (never a traceback for a
user's mistake).
"""

from __future__ import annotations

import sys

import typer
from typer.core import TyperOption

from railldv.errors import RailLdvError


def _flags_show_no_type() -> None:
    """``--help`` lists on/off options without a type: this typer prints ``--force <bool>``
    (and ``--help <bool>``) as if they took a value. Flags still parse as before."""
    display = TyperOption.display_type_rich
    if getattr(display, "railldv_flags", False):
        return

    def display_type_rich(self: TyperOption, ctx: typer.Context) -> str | None:
        return None if self.is_flag else display(self, ctx)

    display_type_rich.railldv_flags = True  # type: ignore[attr-defined]
    TyperOption.display_type_rich = display_type_rich  # type: ignore[method-assign]


_flags_show_no_type()

app = typer.Typer(
    name="railldv",
    help="Train-borne LDV measurement of railway track: simulate, separate, study, process.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)


def _register() -> None:
    from railldv.cli import (
        assess_cmd,
        bench_cmd,
        calibrate_cmd,
        campaign_cmd,
        config_cmd,
        import_cmd,
        process_cmd,
        query_cmd,
        receptance_cmd,
        separate_cmd,
        simulate_cmd,
        speckle_cmd,
        study_cmd,
        synth_cmd,
        validate_cmd,
    )

    app.command("study")(study_cmd.study)
    app.command("simulate")(simulate_cmd.simulate)
    app.command("speckle")(speckle_cmd.speckle)
    app.command("receptance")(receptance_cmd.receptance)
    app.command("separate")(separate_cmd.separate)
    app.command("import")(import_cmd.import_recording)
    app.command("query")(query_cmd.query)
    app.add_typer(config_cmd.app, name="config")
    app.command("bench")(bench_cmd.bench)
    app.command("process")(process_cmd.process)
    app.command("synth-recording")(synth_cmd.synth_recording)
    app.command("validate")(validate_cmd.validate)
    app.command("calibrate")(calibrate_cmd.calibrate)
    app.command("assess")(assess_cmd.assess)
    app.command("campaign")(campaign_cmd.campaign)


def _print_version(value: bool) -> None:
    if value:
        from railldv.provenance import package_version

        typer.echo(package_version())
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", help="Print the version and exit.", callback=_print_version,
        is_eager=True,
    ),
) -> None:
    """Train-borne LDV measurement of railway track."""


_register()


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point: railldv errors become one line and exit code 2."""
    import warnings

    from railldv.cli._common import err_console, styled

    plain = warnings.showwarning

    def one_line(message, category, filename, lineno, file=None, line=None):
        # the model's own advice is one line, not Python's file:line form; looked up only
        # once the model is loaded (importing railldv.dynamics costs seconds of numba
        # set-up, which ``railldv process`` never needs)
        convergence = sys.modules.get("railldv.dynamics.convergence")
        if convergence is not None and issubclass(category, convergence.ConvergenceWarning):
            err_console.print(styled("warning:", "bold yellow", message), highlight=False,
                              soft_wrap=True)
        else:
            plain(message, category, filename, lineno, file, line)

    warnings.showwarning = one_line
    try:
        app(args=argv)
    except RailLdvError as exc:
        err_console.print(styled("error:", "bold red", exc), highlight=False, soft_wrap=True)
        sys.exit(2)
    except KeyboardInterrupt:
        err_console.print(styled("interrupted", "bold red", ""))
        sys.exit(130)

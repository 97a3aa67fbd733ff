"""Command-line interface of flatbrake (the only module that parses arguments).

Every error the library raises on purpose (:class:`~flatbrake.errors.FlatbrakeError`) is
turned into a one-line message on standard error and exit status 2; so are click's own
usage errors. Results are written to a temporary name and moved into place, so a failed
run leaves no partial file.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

# One BLAS thread, set before numpy loads: the linear algebra of a run is on matrices of a few
# rows (the shaping filter's matrix exponential, 5x5), where OpenBLAS's threads cost more than
# they give (docs/execute.md, "Costs"); dask's worker processes get the same from their nanny.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import click  # noqa: E402 - after the thread settings

from flatbrake.cli_common import compile_notice  # noqa: E402
from flatbrake.cli_study import study  # noqa: E402
from flatbrake.errors import FlatbrakeError, ParameterError  # noqa: E402
from flatbrake.files import atomic_path  # noqa: E402

EXIT_USAGE = 2


# --------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------
def _existing_folder(ctx: click.Context, param: click.Parameter, value: Path | None) -> Path | None:
    """Option callback of an output FILE: its folder must exist (refused before any work)."""
    if value is not None and not Path(value).parent.is_dir():
        raise click.BadParameter(f"folder {Path(value).parent} does not exist (it is not created)",
                                 ctx=ctx, param=param)
    return value


def parse_assignments(items: Sequence[str], what: str = "--param") -> dict[str, float]:
    """Parse ``NAME=VALUE`` pairs with numeric values."""
    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ParameterError(f"{what} expects NAME=VALUE, got {item!r}")
        try:
            number = float(value)
        except ValueError:
            raise ParameterError(f"{what} {name}: value {value!r} is not a number") from None
        if not math.isfinite(number):
            raise ParameterError(f"{what} {name}: value {value!r} is not finite")
        out[name] = number
    return out


class FiniteRange(click.FloatRange):
    """A float range that also refuses NaN and infinities (click's own range lets NaN through)."""

    name = "float range"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        rv = super().convert(value, param, ctx)
        if not math.isfinite(rv):
            self.fail(f"{rv} is not a finite number in the range {self._describe_range()}.", param, ctx)
        return rv


#: positive finite numbers
POSITIVE = FiniteRange(0.0, min_open=True)
#: tyre normal loads in N: 1 N to 100 kN (ten tonnes on one tyre)
LOAD = FiniteRange(1.0, 1e5)
#: vehicle speeds in m/s: 0.1 m/s to 400 km/h (the top of the scenarios' initial_speed_kmh)
SPEED = FiniteRange(0.1, 400.0 / 3.6)


def _echo_table(rows: Sequence[tuple[str, Any]]) -> None:
    width = max((len(k) for k, _ in rows), default=0)
    for key, value in rows:
        if isinstance(value, float):
            text = f"{value:.6g}"
        elif value is None:
            text = "-"
        else:
            text = str(value)
        click.echo(f"{key:<{width}}  {text}")


def _error_line(message: object) -> str:
    """``flatbrake: error: ...`` on one printable line: a control character a user typed (a
    line or record separator inside a ``--set``) is shown escaped instead of breaking it."""
    text = str(message)
    return "flatbrake: error: " + "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class _Group(click.Group):
    """Click group whose errors become one-line messages with exit status 2."""

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except FlatbrakeError as exc:
            click.echo(_error_line(exc), err=True)
            ctx.exit(EXIT_USAGE)
        except BrokenPipeError:
            raise  # the reader of standard output has gone: quiet, see main()
        except OSError as exc:
            click.echo(_error_line(f"{exc.strerror or exc}: {exc.filename or ''}".rstrip(": ")), err=True)
            ctx.exit(EXIT_USAGE)


# --------------------------------------------------------------------------------------
# root
# --------------------------------------------------------------------------------------
@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="flatbrake")
def cli() -> None:
    """flatbrake: model-based continuous brake control including tyre behaviour.

    All inputs and outputs are SI unless an option's name says otherwise (km/h, deg).
    """


cli.add_command(study)


# --------------------------------------------------------------------------------------
# tyre
# --------------------------------------------------------------------------------------
@cli.group(cls=_Group)
def tyre() -> None:
    """Tyre models: steady-state curves, default parameters, empirical fits."""


def _model_choice() -> click.Choice:
    from flatbrake.tyre.curves import CURVE_MODELS

    return click.Choice(list(CURVE_MODELS))


@tyre.command("curve")
@click.option("--model", "model", type=_model_choice(), default="lugre-lumped", show_default=True,
              help="Tyre model.")
@click.option("--param", "params", multiple=True, metavar="NAME=VALUE",
              help="Override a model parameter (SI units; see `flatbrake tyre params`). Repeatable.")
@click.option("--surface", default=None, help="Named road surface (dry, wet, snow, ice, ...).")
@click.option("--tir", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Magic Formula property file (.tir); default: the bundled sample.")
@click.option("--fn", "fn", type=LOAD, default=None, help="Normal load in N [default: quarter car m*g].")
@click.option("--vx", "vx", type=SPEED, default=20.0, show_default=True,
              help="Speed in m/s (speed-dependent models).")
@click.option("--slip-max", type=FiniteRange(0.0, 1.0, min_open=True), default=1.0, show_default=True,
              help="Largest practical slip.")
@click.option("--points", type=click.IntRange(2, 100000), default=201, show_default=True,
              help="Number of slip points.")
@click.option("--slip-angle-deg", type=FiniteRange(-90.0, 90.0, min_open=True, max_open=True), default=None,
              help="Slip angle in degrees: combined slip, adds lateral_force_n (brush model).")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              callback=_existing_folder,
              help="Write the curve as CSV (columns practical_slip,theoretical_slip,brake_force_n; "
                   "its folder must exist).")
@click.option("--plot", type=click.Path(dir_okay=False, path_type=Path), default=None,
              callback=_existing_folder, help="Write a PNG plot of the curve (its folder must exist).")
def tyre_curve(model: str, params: tuple[str, ...], surface: str | None, tir: Path | None, fn: float | None,
               vx: float, slip_max: float, points: int, slip_angle_deg: float | None, out: Path | None,
               plot: Path | None) -> None:
    """Steady-state brake force against practical slip.

    Prints the peak (friction coefficient and slip); --out writes the CSV, --plot a PNG.
    """
    import numpy as np

    from flatbrake.tyre.curves import model_params, steady_curve
    from flatbrake.vehicle.params import QuarterCarParams

    p = model_params(model, surface=surface, tir=tir, overrides=parse_assignments(params))
    load = QuarterCarParams().normal_load if fn is None else fn
    alpha = None if slip_angle_deg is None else math.radians(slip_angle_deg)
    curve = steady_curve(model, p, np.linspace(0.0, slip_max, points), fn=load, vx=vx, slip_angle=alpha)
    if not np.all(np.isfinite(curve.brake_force)):
        given = " ".join(f"--param {item}" for item in params) or f"--model {model}"
        raise ParameterError(f"{given}: the steady force is not finite on this curve "
                             "(a parameter far outside its physical range)")
    i = int(np.argmax(curve.brake_force))
    _echo_table([
        ("model", model),
        ("normal_load_n", load),
        ("speed_m_s", vx),
        ("peak_mu", float(curve.brake_force[i] / load)),
        ("peak_practical_slip", float(curve.practical_slip[i])),
        ("mu_at_max_slip", float(curve.brake_force[-1] / load)),
    ])
    if out is not None:
        _write_curve_csv(curve, out)
        click.echo(f"wrote {out}")
    if plot is not None:
        from flatbrake.report.tyre_plots import plot_curve

        fig = plot_curve(curve, fn=load, vx=vx)
        with atomic_path(plot) as tmp:
            fig.savefig(tmp, format="png", dpi=120)
        click.echo(f"wrote {plot}")


def _write_curve_csv(curve: Any, out: Path) -> None:
    import numpy as np

    cols = [curve.practical_slip, curve.theoretical_slip, curve.brake_force]
    header = "practical_slip,theoretical_slip,brake_force_n"
    if curve.lateral_force is not None:
        cols.append(curve.lateral_force)
        header += ",lateral_force_n"
    with atomic_path(out) as tmp:
        np.savetxt(tmp, np.column_stack(cols), delimiter=",", header=header, comments="", fmt="%.10g")


@tyre.command("params")
@click.option("--model", "model", type=_model_choice(), default="lugre-lumped", show_default=True)
@click.option("--surface", default=None, help="Named road surface.")
def tyre_params(model: str, surface: str | None) -> None:
    """Print a model's default parameters as TOML (units and ranges as comments)."""
    from flatbrake.io.params_toml import params_to_toml
    from flatbrake.tyre.curves import model_params

    click.echo(params_to_toml(model_params(model, surface=surface), table="tyre"), nl=False)


@tyre.command("fit")
@click.option("--target", type=click.Choice(["burckhardt", "magic-formula", "csv"]), required=True,
              help="Empirical characteristic to fit the lumped LuGre model to.")
@click.option("--surface", default=None, help="Burckhardt surface (dry, wet, concrete, snow, ice, ...).")
@click.option("--tir", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Magic Formula property file (default: the bundled sample).")
@click.option("--csv", "csv_path", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="CSV of measured points: slip and force (N) or mu, optionally speed (m/s).")
@click.option("--vx", "speeds", multiple=True, type=SPEED,
              help="Fit speed in m/s (repeatable) [default: 10, 20, 30].")
@click.option("--fn", "fn", type=LOAD, default=None,
              help="Normal load in N (MF load; converts CSV forces to mu).")
@click.option("--max-rms", type=FiniteRange(0.0, 1.0, min_open=True), default=None,
              help="Refuse a fit whose RMS residual in mu exceeds this [default: 0.12].")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              callback=_existing_folder,
              help="TOML file with the fitted [tyre] table (usable by scenario files; "
                   "its folder must exist).")
def tyre_fit(target: str, surface: str | None, tir: Path | None, csv_path: Path | None,
             speeds: tuple[float, ...], fn: float | None, max_rms: float | None, out: Path) -> None:
    """Fit lumped LuGre parameters to an empirical steady-state curve (thesis §2.5.5).

    Prints the residual and the fitted against the target peak per speed; a fit that does
    not converge or misses the residual threshold is an error (exit status 2, no file).
    """
    from flatbrake.tyre.fit import DEFAULT_FIT_SPEEDS, FitOptions, fit_from_target

    options = FitOptions() if max_rms is None else FitOptions(max_rms=max_rms)
    result = fit_from_target(target, surface=surface, tir=tir, csv=csv_path,
                             speeds=speeds or DEFAULT_FIT_SPEEDS, fn=fn, options=options)
    for line in result.summary_lines():
        click.echo(line)
    text = result.to_toml()
    with atomic_path(out) as tmp:
        tmp.write_text(text, encoding="utf-8")
    click.echo(f"wrote {out}")


@cli.command("figures")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("figures"),
              show_default=True, help="Directory for the PNG files.")
@click.option("--only", "only", multiple=True, metavar="NAME",
              help="Build only this figure or group (repeatable); see --list.")
@click.option("--list", "list_only", is_flag=True, help="List the figures and exit.")
def figures_cmd(out: Path, only: tuple[str, ...], list_only: bool) -> None:
    """Regenerate the thesis's figures (chapter 2 and on) and flatbrake's own as PNG files."""
    from flatbrake.report.figures import select_figures

    specs = select_figures(only)
    if list_only:
        for spec in specs:
            click.echo(f"{spec.name:28s} [{spec.group}] {spec.caption}")
        return
    out.mkdir(parents=True, exist_ok=True)
    for spec in specs:
        fig = spec.build()
        target = out / f"{spec.name}.png"
        with atomic_path(target) as tmp:
            fig.savefig(tmp, format="png", dpi=130)
        click.echo(f"wrote {target}  ({spec.caption})")


# --------------------------------------------------------------------------------------
# analyse
# --------------------------------------------------------------------------------------
@cli.group("analyse", invoke_without_command=True)
@click.option("--surface", "surfaces", multiple=True, metavar="NAME",
              help="Built-in surface (repeatable) [default: dry, wet, snow, ice].")
@click.option("--speed", "speeds", multiple=True, type=click.FloatRange(0.0, min_open=True), metavar="M/S",
              help="Vehicle speed in m/s (repeatable) [default: 10, 20, 30].")
@click.option("--actuator", type=click.Choice(["ideal", "lag", "hydraulic", "servo-valve"]),
              default="hydraulic", show_default=True,
              help="Brake actuator model (servo-valve: its small-signal part, the hydraulic second order).")
@click.option("--tau", type=float, default=0.02, show_default=True,
              help="Lag time constant in s (--actuator lag).")
@click.option("--omega-n", "omega_n", type=float, default=2 * math.pi * 15.0, show_default=True,
              help="Natural frequency in rad/s (--actuator hydraulic, servo-valve).")
@click.option("--zeta", type=float, default=0.7, show_default=True,
              help="Damping ratio (--actuator hydraulic, servo-valve).")
@click.option("--delay", type=float, default=0.005, show_default=True,
              help="Pure delay of the actuator in s.")
@click.option("--gain", type=click.FloatRange(0.0, min_open=True), default=30.0, show_default=True,
              help="Inner-loop P gain in N m s/rad at which the margins are given.")
@click.option("--pm", "pm_target", type=click.FloatRange(0.0, 180.0, min_open=True, max_open=True),
              default=50.0, show_default=True, help="Phase-margin target in deg for the suggested gain.")
@click.option("--order", type=click.Choice(["full", "reduced"]), default="full", show_default=True,
              help="Local plant: frozen-speed wheel + tyre (full) or wheel with steady tyre (reduced).")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Directory for analysis.csv and the figures (eigenvalues.png, gain_limits.png).")
@click.pass_context
def analyse_cmd(ctx: click.Context, surfaces: tuple[str, ...], speeds: tuple[float, ...], actuator: str,
                tau: float, omega_n: float, zeta: float, delay: float, gain: float, pm_target: float,
                order: str, out: Path | None) -> None:
    """Local linear analysis of the inner wheel-speed loop (thesis §6.2, §6.4, App. III).

    Per surface and speed: the friction peak, the minimal P gain for local stability over
    all slips beyond the peak (K_min), the upper limit from the actuator (K_max, at that
    slip and at the peak), gain and phase margins at --gain, and the largest gain with the
    --pm phase margin. Gains in N m s/rad. See docs/analysis.md.

    `flatbrake analyse bandwidth`: the actuator bandwidth the feed-forward needs
    (docs/actuator-bandwidth.md); the options above belong to the loop analysis only.
    """
    if ctx.invoked_subcommand is not None:
        return
    from flatbrake.analysis.gains import analysis_table, format_table, table_csv
    from flatbrake.vehicle.params import ActuatorParams

    act = ActuatorParams(kind=actuator, tau=tau, omega_n=omega_n, zeta=zeta, delay=delay)
    names = surfaces or ("dry", "wet", "snow", "ice")
    vxs = speeds or (10.0, 20.0, 30.0)
    rows = analysis_table(names, vxs, act, gain, pm_target=pm_target, order=order)
    click.echo(f"actuator {actuator} (tau {tau:g} s, omega_n {omega_n:g} rad/s, zeta {zeta:g}, "
               f"delay {delay:g} s), plant {order}, margins at K = {gain:g} N m s/rad, "
               f"PM target {pm_target:g} deg")
    click.echo(format_table(rows))
    if out is None:
        return
    from flatbrake.report.fig_analysis import fig_eigenvalues_vs_slip, fig_gain_limits

    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / "analysis.csv") as tmp:
        tmp.write_text(table_csv(rows), encoding="utf-8")
    figures = {"eigenvalues.png": fig_eigenvalues_vs_slip(names[0], vxs, kp=gain),
               "gain_limits.png": fig_gain_limits(names, vxs[len(vxs) // 2],
                                                  {f"{actuator} (this run)": act})}
    for fname, fig in figures.items():
        with atomic_path(out / fname) as tmp:
            fig.savefig(tmp, format="png", dpi=130)
    click.echo(f"wrote {out}/ (analysis.csv, {', '.join(figures)})")


@analyse_cmd.command("bandwidth", short_help="Actuator bandwidth the feed-forward needs vs brake types.")
@click.option("--order", type=click.IntRange(3, 12), default=3, show_default=True,
              help="Shaping filter order.")
@click.option("--omega", type=click.FloatRange(0.0, 1.0e4, min_open=True), default=25.0, show_default=True,
              help="Shaping filter pole in rad/s.")
@click.option("--decel", type=click.FloatRange(0.0, min_open=True), default=7.84532, show_default=True,
              help="Requested deceleration step in m/s^2 (the request amplitude).")
@click.option("--speed", type=click.FloatRange(0.0, min_open=True), default=50 / 3.6, show_default=True,
              help="Speed at the step in m/s.")
@click.option("--surface", default="dry", show_default=True, help="Built-in surface of the inverse's model.")
@click.option("--tol", type=click.FloatRange(0.0, 1.0, min_open=True, max_open=True), default=0.1,
              show_default=True, help="Follow tolerance: max |M - M_ff| / M_ff(end).")
@click.option("--flow-gain", "flow_gain", type=click.FloatRange(0.0, min_open=True), default=None,
              help="Flow gain in 1/s of the servo-valve brake types [default: 10 and 2 (low flow)].")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Directory for bandwidth.csv, demand.csv and bandwidth.png.")
def analyse_bandwidth_cmd(order: int, omega: float, decel: float, speed: float, surface: str, tol: float,
                          flow_gain: float | None, out: Path | None) -> None:
    """Actuator bandwidth the feed-forward needs (thesis ch. 9; docs/actuator-bandwidth.md).

    The torque the flatness feed-forward asks for after a --decel step through the shaping
    filter (--order, --omega), its peak rate and spectrum; per actuator type its -3 dB
    bandwidth, the follow error and the slowest actuator of its kind that follows within --tol.
    """
    import dataclasses

    from flatbrake.analysis.bandwidth import (
        ACTUATOR_TYPES,
        REFERENCE_ACTUATORS,
        bandwidth_table,
        format_bandwidth_table,
        nominal_model,
        table_csv,
        torque_demand,
    )

    acts = dict(ACTUATOR_TYPES)
    if flow_gain is not None:
        acts = {k: dataclasses.replace(a, flow_gain=flow_gain) if a.kind == "servo-valve" else a
                for k, a in acts.items()}
    demand = torque_demand(order, omega, decel, v0=speed, model=nominal_model(surface))
    rows = bandwidth_table(demand, acts, tol)
    reference = bandwidth_table(demand, REFERENCE_ACTUATORS, tol)
    click.echo(f"demand: order {order}, omega {omega:g} rad/s, step {decel:g} m/s^2 at {speed:.2f} m/s "
               f"on {surface}: torque {demand.final:.1f} N m (peak {demand.peak_torque:.1f}), peak rate "
               f"{demand.peak_rate:.0f} N m/s, rate spectrum -3 dB {demand.f_3db:.2f} Hz, 99 % energy below "
               f"{demand.f_99:.2f} Hz; tol {tol:g}")
    click.echo(format_bandwidth_table(rows))
    click.echo("what would suffice (one limitation, no delay):")
    click.echo(format_bandwidth_table(reference))
    if out is None:
        return
    from flatbrake.report.fig_bandwidth import fig_bandwidth

    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / "bandwidth.csv") as tmp:
        tmp.write_text(table_csv(rows + reference), encoding="utf-8")
    with atomic_path(out / "demand.csv") as tmp:
        body = "\n".join(f"{t:.6g},{m:.9g},{r:.9g}" for t, m, r in zip(demand.t, demand.torque, demand.rate,
                                                                         strict=True))
        tmp.write_text("t_s,torque_nm,rate_nm_per_s\n" + body + "\n", encoding="utf-8")
    fig = fig_bandwidth(demand, acts, tol)
    with atomic_path(out / "bandwidth.png") as tmp:
        fig.savefig(tmp, format="png", dpi=130)
    click.echo(f"wrote {out}/ (bandwidth.csv, demand.csv, bandwidth.png)")


# --------------------------------------------------------------------------------------
# simulate / scenarios
# --------------------------------------------------------------------------------------
DEFAULT_SCENARIO = "emergency-dry"


@contextmanager
def _progress_bar(enabled: bool) -> Iterator[Any]:
    """A tqdm bar over simulated time, shown only for runs that take longer than a second."""
    if not enabled:
        yield None
        return
    from tqdm import tqdm

    bar = tqdm(total=1.0, unit="s sim", delay=1.0, leave=False, file=sys.stderr,
               disable=not sys.stderr.isatty(),
               bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s simulated [{elapsed}]")

    def update(t_done: float, t_total: float) -> None:
        bar.total = t_total
        bar.n = min(t_done, t_total)
        bar.refresh()

    try:
        yield update
    finally:
        bar.close()


_announce_compile = compile_notice(lambda plant, controller: f"the simulator for {plant} + {controller}")


def _install_compile_notice() -> None:
    """Say on standard error when a run has to compile its kernels first (see _announce_compile)."""
    from flatbrake.sim.simulator import set_compile_hook

    set_compile_hook(_announce_compile)


def _rate_option(ctx: click.Context, param: click.Parameter, value: str) -> float | None:
    """``--record-rate``: ``full`` (None) or a finite positive number of samples per second."""
    if value.strip().lower() == "full":
        return None
    try:
        rate = float(value)
    except ValueError:
        raise click.BadParameter(f"{value!r} is neither a number (Hz) nor full", ctx=ctx,
                                 param=param) from None
    if not math.isfinite(rate) or rate <= 0.0:
        raise click.BadParameter(f"{value!r} must be a finite positive number of samples per second, or full",
                                 ctx=ctx, param=param)
    return rate


@cli.command("simulate")
@click.option("--scenario", "scenario", default=DEFAULT_SCENARIO, show_default=True, metavar="NAME|FILE",
              help="Built-in scenario name (see `flatbrake scenarios list`) or a scenario TOML file.")
@click.option("--controller", "controller", default=None, metavar="NAME",
              help="Controller replacing the scenario's own (with its default parameters) "
                   "[default: the scenario's controller: flatness, the thesis controller, for the "
                   "built-in scenarios; bang-bang for the Simulink demo].")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="Override a scenario value by dotted key, e.g. plant.mass=420, or with "
                   "--controller constant: controller.params.torque=900 (repeatable; applied after "
                   "--controller; SI units, speeds in km/h where the key says).")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("out"),
              show_default=True, help="Directory for timeseries.csv, summary.json, plots.png, scenario.toml.")
@click.option("--no-plot", is_flag=True, help="Skip plots.png.")
@click.option("--record-rate", "record_rate", default="full", show_default=True, metavar="HZ|full",
              callback=_rate_option,
              help="Samples per second of the written time series, in float32 (e.g. 100); full: every "
                   "recorded sample (1 / (sim.dt_plant * sim.record_every), 1 kHz in the built-in "
                   "scenarios) in float64. Metrics and plot always use every sample.")
@click.option("--series-format", "series_format", type=click.Choice(["csv", "parquet"]), default="csv",
              show_default=True, help="File of the time series: timeseries.csv or timeseries.parquet.")
@click.option("--quiet", is_flag=True, help="No progress bar and no summary table.")
def simulate_cmd(scenario: str, controller: str | None, overrides: tuple[str, ...], out: Path,
                 no_plot: bool, record_rate: float | None, series_format: str, quiet: bool) -> None:
    """Simulate one braking scenario and write its time series, metrics and plots.

    Defaults: the dry-asphalt emergency stop from 100 km/h with the scenario's controller.
    Writes OUT/timeseries.csv (SI units; every recorded sample, or float32 at --record-rate;
    timeseries.parquet with --series-format parquet), OUT/summary.json (metrics, units in the key
    names; under "run" the scenario, its hash, controller, overrides, version, date and the
    series file's rate and type),
    OUT/plots.png and OUT/scenario.toml (the resolved scenario: --scenario OUT/scenario.toml
    replays the run); prints the summary, and a warning when the run did not stop.
    """
    from flatbrake.report.plot_worker import start_plot_worker

    # matplotlib is imported and the plot drawn by a child process while this one simulates
    plotter = None if no_plot else start_plot_worker()
    try:
        _simulate(scenario, controller, overrides, out, no_plot, record_rate, series_format, quiet, plotter)
    finally:
        if plotter is not None:
            plotter.close()


def _simulate(scenario: str, controller: str | None, overrides: tuple[str, ...], out: Path, no_plot: bool,
              record_rate: float | None, series_format: str, quiet: bool, plotter: Any) -> None:
    from flatbrake.experiments.run import load_scenario, run_scenario, scenario_toml
    from flatbrake.experiments.summary import summary
    from flatbrake.report.run_files import RUN_KEY, record_step, run_metadata, series_file, write_outputs
    from flatbrake.report.tables import format_summary

    sc = load_scenario(scenario, overrides=overrides, controller=controller)
    recorded_hz = 1.0 / (sc.sim.dt_plant * sc.sim.record_every)
    step = record_step(record_rate, recorded_hz) if record_rate is not None else None
    _install_compile_notice()
    with _progress_bar(not quiet) as progress:
        result = run_scenario(sc, progress=progress)
    metrics = summary(result, sc)
    text = scenario_toml(sc)
    meta = run_metadata(sc.name, text, sc.controller.name, overrides=overrides, source=scenario)
    meta["series"] = {"file": series_file(series_format), "rate_hz": recorded_hz / (step or 1),
                      "dtype": "float64" if step is None else "float32"}
    write_outputs(result, {**metrics, RUN_KEY: meta}, out, plots=not no_plot, scenario_toml=text,
                  record_step=step, series_format=series_format, plotter=plotter)
    if not quiet:
        click.echo(f"scenario {sc.name}, controller {sc.controller.name}")
        click.echo(format_summary(metrics))
        click.echo(f"wrote {out}/")
    if not metrics["stopped"]:
        _warn_no_stop(result, sc.sim)


def _warn_no_stop(result: Any, sim: Any) -> None:
    """One line on standard error: the run diverged or hit the time-out before the car stopped."""
    vx = result.vehicle["vx"]
    if result.meta.get("stop_reason") == "non_finite":
        t_end = float(result.t[-1]) if len(result.t) else 0.0
        click.echo(f"flatbrake: warning: no stop: the integration diverged (non-finite state) at "
                   f"t = {t_end:g} s; the plant is too stiff for sim.dt_plant = {sim.dt_plant:g} s with "
                   f"at most sim.max_substeps = {sim.max_substeps} RK4 sub-steps: check the plant and tyre "
                   "parameters (summary.json: stopped false, stop_reason non_finite)", err=True)
        return
    t_max = sim.t_max
    speed = f" at {float(vx[-1]) * 3.6:.1f} km/h" if len(vx) else ""
    click.echo(f"flatbrake: warning: no stop: the run reached sim.t_max = {t_max:g} s{speed} "
               "(summary.json: stopped false, stop_reason t_max)", err=True)


@cli.group("scenarios", cls=_Group, invoke_without_command=True)
@click.pass_context
def scenarios_cmd(ctx: click.Context) -> None:
    """The built-in scenarios: list them, or show one in full as TOML."""
    if ctx.invoked_subcommand is None:
        ctx.invoke(scenarios_list)


@scenarios_cmd.command("list")
def scenarios_list() -> None:
    """List the built-in scenarios with their descriptions."""
    from flatbrake.io.scenario import list_scenarios

    rows = list_scenarios()
    width = max(len(name) for name, _ in rows)
    for name, description in rows:
        click.echo(f"{name:<{width}}  {description}")


@scenarios_cmd.command("show")
@click.argument("name", metavar="NAME|FILE")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE", help="Override a value first.")
def scenarios_show(name: str, overrides: tuple[str, ...]) -> None:
    """Print a scenario in full as TOML: every plant and controller parameter, for copying."""
    from flatbrake.experiments.run import load_scenario, scenario_toml

    click.echo(scenario_toml(load_scenario(name, overrides=overrides)), nl=False)


# --------------------------------------------------------------------------------------
# compare
# --------------------------------------------------------------------------------------
@cli.command("compare")
@click.option("--suite", "suite", default="standard", show_default=True,
              metavar="standard|half-car|NAME|FILE",
              help="`standard` (the built-in suite), `half-car` (the half-car suite), a suite file (one "
                   "scenario name or file per line, or TOML with scenarios = [...]), or a single scenario "
                   "name or file.")
@click.option("--controllers", "controllers", default=None, metavar="A,B,...",
              help="Comma-separated controller names [default: every registered controller except none "
                   "and constant]. The ideal reference (d_ideal) is always shown.")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("compare"),
              show_default=True, help="Directory for results.csv, results.md, meta.json, scenarios/, "
              "report.html (and runs/ with --series).")
@click.option("--jobs", type=click.IntRange(min=1), default=None,
              help="Worker processes of the local cluster [default: number of CPUs; 1: in this process].")
@click.option("--scheduler", default=None, metavar="tcp://HOST:PORT",
              help="Run on an existing dask cluster (started with `dask scheduler` and `dask worker`) "
                   "instead of a local one.")
@click.option("--series", is_flag=True,
              help="Also write every run's time series, OUT/runs/SCENARIO/CONTROLLER.csv.gz (all columns, "
                   "every recorded sample; a few hundred MB for the standard suite).")
@click.option("--quiet", is_flag=True, help="No progress bar and no table.")
def compare_cmd(suite: str, controllers: str | None, out: Path, jobs: int | None, scheduler: str | None,
                series: bool, quiet: bool) -> None:
    """Run every controller on every scenario of a suite and write tables and an HTML report.

    Writes OUT/results.csv (one row per scenario x controller, every summary metric),
    OUT/results.md (tables, best per scenario in bold), OUT/meta.json (version, date, suite,
    controllers, each run's scenario hash and outcome), OUT/scenarios/SCENARIO/CONTROLLER.toml
    (each run's resolved scenario, for `simulate --scenario`), OUT/report.html
    (self-contained) and with --series OUT/runs/SCENARIO/CONTROLLER.csv.gz (time series);
    prints the tables. A failed run is an error row (column `error`), not the end of the batch.
    The runs go to a local dask cluster over all cores, or to --scheduler.
    """
    from flatbrake.experiments.compare import cluster_runner, compare, resolve_controllers
    from flatbrake.experiments.execute import Cluster
    from flatbrake.experiments.suite import load_suite
    from flatbrake.report.compare_files import write_comparison
    from flatbrake.report.tables import results_markdown

    # no --controllers: compare() gives each scenario the default controllers that drive its
    # plant's wheels (the half-car ones only the half car); a given list is checked here first
    the_suite = load_suite(suite)
    names = resolve_controllers(controllers) if controllers is not None else None
    with Cluster(scheduler, jobs) as cluster:  # the runs, then the report's figures, on one cluster
        runs = compare(the_suite, names, runner=cluster_runner(cluster=cluster), progress=not quiet,
                       series="full" if series else "plot")
        write_comparison(runs, out, figure_map=cluster.map)
    if not quiet:
        click.echo(results_markdown(runs))
        listed = "runs/, " if series else ""
        click.echo(f"wrote {out}/ (results.csv, results.md, meta.json, {listed}scenarios/, report.html)")
    if runs.errors:
        click.echo(f"flatbrake: warning: {len(runs.errors)} of {len(runs.outcomes)} runs failed; "
                   "see the error column of results.csv", err=True)
    no_stop = [o for o in runs.outcomes if o.summary is not None and not o.summary.get("stopped", True)]
    if no_stop:
        pairs = ", ".join(f"{o.scenario} x {o.controller}" for o in no_stop[:5])
        more = f" and {len(no_stop) - 5} more" if len(no_stop) > 5 else ""
        click.echo(f"flatbrake: warning: {len(no_stop)} of {len(runs.outcomes)} runs did not stop before "
                   f"sim.t_max ({pairs}{more}); stopped false, stop_reason t_max in results.csv", err=True)


# --------------------------------------------------------------------------------------
# warmup
# --------------------------------------------------------------------------------------
def _name_list(value: str, known: Sequence[str], what: str) -> list[str]:
    """``all`` or a comma-separated list of names out of ``known`` (``registration.name_list``)."""
    from flatbrake.registration import name_list

    return list(name_list(value, known, what, everything="all"))


@cli.command("warmup")
@click.option("--controllers", "controllers", default="all", show_default=True, metavar="A,B,...|all",
              help="Comma-separated controller names, or all registered controllers.")
@click.option("--plants", "plants", default="all", show_default=True, metavar="quarter-car,rigid-ring|all",
              help="Comma-separated plant names, or all registered plants.")
def warmup_cmd(controllers: str, plants: str) -> None:
    """Compile the simulator's kernels ahead and cache them on disk, once per plant and controller.

    A run compiles the kernel of its (plant, controller) pair the first time it is used
    after an install or upgrade (usually 1-2 min on 2 cores); later runs load it from numba's disk cache.
    Prints one line per pair with the time it took; quick when everything is cached. A
    controller is compiled only for the plants whose number of braked wheels it drives (the
    half-car controllers for the half car).
    """
    import time

    from flatbrake.control.registry import CONTROLLERS
    from flatbrake.experiments.run import build_run, load_scenario
    from flatbrake.sim.simulator import warm_up
    from flatbrake.vehicle.registry import PLANTS

    names = _name_list(controllers, list(CONTROLLERS), "--controllers")
    plant_names = _name_list(plants, list(PLANTS), "--plants")
    n_compiled = n_pairs = 0
    t_all = time.perf_counter()
    for plant in plant_names:
        for name in names:
            counts = CONTROLLERS[name].wheel_counts
            if counts is not None and PLANTS[plant].n_wheels not in counts:
                if controllers.strip() != "all":  # asked for by name: say why it is not compiled
                    click.echo(f"{plant} + {name}: skipped ({name} drives {' or '.join(map(str, counts))} "
                               f"braked wheels, {plant} has {PLANTS[plant].n_wheels})")
                continue
            n_pairs += 1
            sc = load_scenario(DEFAULT_SCENARIO, overrides=[f"plant.model={plant}"], controller=name)
            setup = build_run(sc)
            click.echo(f"{plant} + {name}: ", nl=False)
            t0 = time.perf_counter()
            compiled = warm_up(setup.plant, setup.controller, v0=sc.v0, request=sc.request, sim=sc.sim,
                               actuator=sc.actuator, sensors=sc.sensors, road=setup.road)
            dt = time.perf_counter() - t0
            n_compiled += compiled
            click.echo(f"compiled in {dt:.1f} s" if compiled else f"cached ({dt:.2f} s)")
    total = time.perf_counter() - t_all
    if n_compiled:
        click.echo(f"compiled {n_compiled} of {n_pairs} in {total:.1f} s; "
                   "cached on disk for later runs")
    else:
        click.echo(f"everything was cached already ({total:.1f} s)")


# --------------------------------------------------------------------------------------
# bench
# --------------------------------------------------------------------------------------
BENCH_KEYS = ("plant_steps_per_s", "half_car_plant_steps_per_s", "controller_steps_per_s",
              "speedup_vs_solve_ivp", "runs_per_min", "controller_step_us")


@cli.command("bench")
@click.option("--json", "as_json", is_flag=True, help="Print the measurements as JSON.")
@click.option("--quick", is_flag=True,
              help="Fewer repetitions, no secondary solve_ivp comparisons and no compile-time runs.")
@click.option("--controller", "controller", default=None, metavar="NAME",
              help="Controller whose compiled step controller_step_us times "
                   "[default: the most expensive registered one, flatness if present].")
def bench_cmd(as_json: bool, quick: bool, controller: str | None) -> None:
    """Measure the compiled simulator: steps per second, speed-up against solve_ivp, runs per minute.

    Prints the headline figures, then the details (timings, accuracy against a tight Radau
    reference, the low-friction (ice) cost, compile times, controller step costs).
    """
    import json

    from flatbrake.control.registry import get_controller
    from flatbrake.experiments.bench import run_bench

    if controller is not None:
        get_controller(controller)  # an unknown name is an error before the long run
    result = run_bench(quick=quick, controller=controller)
    if as_json:
        click.echo(json.dumps(result, indent=2))
        return
    _echo_table([(k, result[k]) for k in BENCH_KEYS])
    click.echo("")
    rows: list[tuple[str, Any]] = []
    for key, value in result["details"].items():
        if isinstance(value, dict):
            rows.extend((f"{key}.{k}", v) for k, v in value.items())
        else:
            rows.append((key, value))
    _echo_table(rows)


# --------------------------------------------------------------------------------------
# export (the group lives in cli_export.py)
# --------------------------------------------------------------------------------------
from flatbrake.cli_export import export as _export  # noqa: E402 - the command group joins the root here

cli.add_command(_export)


#: exit status when standard output is a closed pipe (``flatbrake ... | head``): 128 + SIGPIPE,
#: as a shell reports for a command ended by that signal
EXIT_BROKEN_PIPE = 141


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``flatbrake`` console script; returns the exit status.

    A closed standard output (the reader of a pipe has quit, ``flatbrake ... | head``) ends
    the command quietly with :data:`EXIT_BROKEN_PIPE`.
    """
    try:
        return _main(argv)
    except BrokenPipeError:
        # the rest of the output goes nowhere, also the flush at interpreter exit
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):  # no real file descriptor (captured output)
            pass
        finally:
            os.close(devnull)
        return EXIT_BROKEN_PIPE


def _main(argv: Sequence[str] | None) -> int:
    try:
        rv = cli.main(args=list(argv) if argv is not None else None, prog_name="flatbrake",
                      standalone_mode=False)
    except click.exceptions.Exit as exc:
        return int(exc.exit_code)
    except click.ClickException as exc:
        exc.show()
        return EXIT_USAGE
    except click.exceptions.Abort:
        click.echo("Aborted.", err=True)
        return 1
    except FlatbrakeError as exc:  # raised while parsing (callbacks)
        click.echo(_error_line(exc), err=True)
        return EXIT_USAGE
    # with standalone_mode=False click returns ctx.exit()'s code instead of raising
    return rv if isinstance(rv, int) else 0


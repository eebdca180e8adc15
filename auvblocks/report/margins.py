"""Margin reports: operating point x fault state x loop x controller -> stability margins.

:func:`margin_report` trims the closed loop at hover and at flight speeds, in
each fault state, cuts it at each loop (:func:`auvblocks.linear.loop_transfer`)
and measures the margins (:func:`auvblocks.linear.loop_margins`). The result, a
:class:`MarginReport`, renders to Markdown, HTML (with Bode and Nyquist plots
beside the table) and JSON; ``auvblocks margins`` on the command line writes all
three (:func:`add_arguments`, :func:`run`).
"""

from __future__ import annotations

import argparse
import html
import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._checks import choice, real
from ..blocks.actuators import ACTUATOR_MODELS
from ..blocks.allocation import FAULT_STATES, SURFACE_AUTHORITY_OPTIONS, fault_state
from ..blocks.controllers import CONTROLLERS
from ..blocks.plant import CORIOLIS_OPTIONS
from ..exceptions import ParameterError
from ..linear import (
    LOOPS,
    LoopMargins,
    analysis_diagram,
    available_loops,
    frequency_response,
    linearize,
    loop_margins,
    loop_transfers,
    operating_point,
)
from ..model.params import paper_vehicle

__all__ = [
    "JSON_KEYS",
    "MarginRow",
    "MarginReport",
    "margin_report",
    "add_arguments",
    "run",
    "LIMITATIONS",
]

#: Keys of each row of the JSON report, in order.
JSON_KEYS = (
    "operating_point",
    "speed",
    "fault",
    "loop",
    "controller",
    "gain_margin_db",
    "phase_margin_deg",
    "gain_crossover_rad_s",
    "phase_crossover_rad_s",
    "delay_margin_s",
    "disk_margin",
    "peak_sensitivity",
)

#: What the linear margins cannot show; printed in every report.
LIMITATIONS = (
    "The margins are those of the loops linearised at an equilibrium. There the actuator "
    "rates are zero and every actuator is far from its limit, so the saturation-aware term "
    "of Eq. 30 (k_i exp(lambda (F_i^2 - F_lim^2)) 2 lambda F_i F_dot_i) and its first "
    "derivatives vanish: the baseline and the proposed controller have one and the same "
    "linearisation, and their margins are identical by construction. The saturation of "
    "Eq. 36 is itself a nonlinearity that no linearisation at an unsaturated point sees; the "
    "describing-function view (ct.describing_function_response of a loop with "
    "ct.saturation_nonlinearity) is the next look at it. Fault switching is not analysed "
    "either: each fault state is a separate, time-invariant diagram."
)

_LOOP_TITLES = {
    "u_f": "front thruster command u_f",
    "u_a": "aft thruster command u_a",
    "u_y": "surface command u_y",
    "tauc_Z": "heave channel tauc_Z",
    "tauc_M": "pitch channel tauc_M",
    "tauc_Z,tauc_M": "MIMO [tauc_Z, tauc_M]",
}


@dataclass(frozen=True)
class MarginRow:
    """One entry of the margin matrix."""

    operating_point: str
    speed: float
    fault: int
    loop: str
    controller: str
    margins: LoopMargins

    def to_dict(self) -> dict:
        """The JSON row: :data:`JSON_KEYS`, with None where a margin does not exist."""
        m = self.margins
        return {
            "operating_point": self.operating_point,
            "speed": float(self.speed),
            "fault": int(self.fault),
            "loop": self.loop,
            "controller": self.controller,
            "gain_margin_db": m.gain_margin_db,
            "phase_margin_deg": m.phase_margin_deg,
            "gain_crossover_rad_s": m.gain_crossover_rad_s,
            "phase_crossover_rad_s": m.phase_crossover_rad_s,
            "delay_margin_s": m.delay_margin_s,
            "disk_margin": m.disk_margin,
            "peak_sensitivity": m.peak_sensitivity,
        }


def _label(kind: str, speed: float) -> str:
    return "hover" if kind == "hover" else f"flight {speed:g} m/s"


@dataclass
class MarginReport:
    """The margin matrix: operating point x fault state x loop x controller.

    Attributes
    ----------
    rows : list of MarginRow
    depth : float
        Depth of every operating point [m].
    options : dict
        Model options the report was built with (coriolis, surface authority, ...).
    points : dict
        (operating point label, fault) -> one-line description of the trim and the
        largest real part of the closed-loop poles.
    loops : dict
        (operating point label, fault, loop) -> L(s) of the baseline (for plots).
    build_time_s : float
        Wall time to build the report [s].
    limit_cycles : list of dict, optional
        The describing-function look (``margin_report(describing_function=True)``):
        one entry per actuator-command loop with ``operating_point``, ``fault``,
        ``loop``, ``limit`` and ``intersections`` [(amplitude, frequency [rad/s])];
        None when not computed.
    """

    rows: list[MarginRow]
    depth: float = 50.0
    options: dict = field(default_factory=dict)
    points: dict = field(default_factory=dict)
    loops: dict = field(default_factory=dict)
    build_time_s: float = 0.0
    limit_cycles: list | None = None

    def _df_lines(self) -> list[str]:
        if self.limit_cycles is None:
            return []
        hits = [c for c in self.limit_cycles if c["intersections"]]
        out = [
            f"Saturation of each actuator command (limits 50 N, 50 N, 30 N m) against its "
            f"loop, by ct.describing_function_response; {len(self.limit_cycles)} loops "
            f"checked, {len(hits)} with a predicted limit cycle."
        ]
        for c in hits:
            for a, w in c["intersections"]:
                out.append(
                    f"{c['operating_point']}, fault {c['fault']}, {c['loop']}: "
                    f"amplitude {a:.4g} (limit {c['limit']:g}) at {w:.3g} rad/s "
                    f"(period {2 * np.pi / w:.4g} s)"
                )
        out.append(
            "An intersection on a conditionally stable loop (negative gain margin) "
            "marks the edge of the region of attraction, not a sustained oscillation."
        )
        return out

    # ------------------------------------------------------------------ queries
    def row(
        self,
        operating_point: str,
        fault: int,
        loop: str,
        controller: str = "baseline",
        speed: float | None = None,
    ) -> MarginRow:
        """The row for one cell (``operating_point`` "hover" or "flight")."""
        for r in self.rows:
            if (
                r.operating_point == operating_point
                and r.fault == fault
                and r.loop == loop
                and r.controller == controller
                and (speed is None or r.speed == speed)
            ):
                return r
        raise KeyError(
            f"no row for {operating_point!r}, speed {speed}, fault {fault}, "
            f"loop {loop!r}, controller {controller!r}"
        )

    def to_json(self) -> str:
        """The rows as a JSON list (None -> null)."""
        return json.dumps([r.to_dict() for r in self.rows], indent=1, allow_nan=False)

    # ------------------------------------------------------------------ rendering
    def _header(self) -> list[str]:
        opts = ", ".join(f"{k} = {v}" for k, v in self.options.items())
        return [
            f"Depth {self.depth:g} m; model: {opts}. Built in {self.build_time_s:.1f} s.",
            "Margins of the loop L(s) = -P(s) at the named signal, the diagram cut there "
            "and every other loop closed (negative-feedback convention). GM and PM are the "
            "classical margins at the crossover closest to instability; DM the balanced "
            "disk margin (alpha); Ms the peak sensitivity; 'inf' where a margin does not "
            "exist (no crossover). A failed actuator is removed in its fault state, so "
            "its loop is absent.",
        ]

    @staticmethod
    def _fmt(v, digits=3) -> str:
        return "∞" if v is None else f"{v:.{digits}g}"

    def _cell(self, m: LoopMargins) -> str:
        if m.gain_margin_db is None and m.phase_margin_deg is None and m.disk_margin is None:
            return f"Ms {self._fmt(m.peak_sensitivity)}" + ("" if m.stable else " (unstable)")
        s = (
            f"{self._fmt(m.gain_margin_db)} dB / {self._fmt(m.phase_margin_deg)}° / "
            f"{self._fmt(m.disk_margin)}"
        )
        return s if m.stable else s + " (unstable)"

    def _matrix(self, controller: str = "baseline") -> tuple[list[str], list[list[str]]]:
        keys = []
        for r in self.rows:
            k = (r.operating_point, r.speed, r.fault)
            if k not in keys:
                keys.append(k)
        loops = [lp for lp in LOOPS if any(r.loop == lp for r in self.rows)]
        head = ["operating point", "fault"] + loops
        body = []
        for op, sp, f in keys:
            line = [_label(op, sp), f"{f} ({FAULT_STATES[f][0]})"]
            for lp in loops:
                hit = [
                    r
                    for r in self.rows
                    if (r.operating_point, r.speed, r.fault, r.loop, r.controller)
                    == (op, sp, f, lp, controller)
                ]
                line.append(self._cell(hit[0].margins) if hit else "removed")
            body.append(line)
        return head, body

    def _full(self) -> tuple[list[str], list[list[str]]]:
        head = [
            "operating point",
            "fault",
            "loop",
            "controller",
            "GM (dB)",
            "PM (deg)",
            "w_gc (rad/s)",
            "w_pc (rad/s)",
            "delay margin (s)",
            "disk margin",
            "Ms",
            "stable",
            "note",
        ]
        body = []
        for r in self.rows:
            m = r.margins
            # a MIMO loop has no classical margins: a missing value is "not applicable"
            # (or, for its disk margin without slycot, "not computed"), never infinite
            fmt = (
                self._fmt
                if "," not in r.loop
                else (lambda v, digits=3: "n/a" if v is None else self._fmt(v, digits))
            )
            body.append(
                [
                    _label(r.operating_point, r.speed),
                    str(r.fault),
                    r.loop,
                    r.controller,
                    fmt(m.gain_margin_db),
                    fmt(m.phase_margin_deg),
                    fmt(m.gain_crossover_rad_s),
                    fmt(m.phase_crossover_rad_s),
                    fmt(m.delay_margin_s),
                    fmt(m.disk_margin),
                    self._fmt(m.peak_sensitivity),
                    "yes" if m.stable else "NO",
                    m.note,
                ]
            )
        return head, body

    def _controllers_identical(self) -> bool:
        by = {}
        for r in self.rows:
            by.setdefault((r.operating_point, r.speed, r.fault, r.loop), []).append(r.margins)
        for ms in by.values():
            vals = [
                [
                    np.nan if v is None else v
                    for v in (
                        m.gain_margin_db,
                        m.phase_margin_deg,
                        m.disk_margin,
                        m.peak_sensitivity,
                    )
                ]
                for m in ms
            ]
            if not np.allclose(vals[0], vals[-1], rtol=1e-6, atol=1e-9, equal_nan=True):
                return False
        return True

    def to_markdown(self) -> str:
        """The report as Markdown: header, operating points, margin matrix, full table."""

        def table(head, body):
            out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
            out += ["| " + " | ".join(b) + " |" for b in body]
            return out

        lines = ["# Linear margin report", ""] + self._header() + [""]
        lines += ["## Operating points", ""]
        lines += [f"- **{op}, fault {f}**: {desc}" for (op, f), desc in self.points.items()]
        lines += ["", "## Margin matrix (baseline; GM / PM / disk margin)", ""]
        lines += table(*self._matrix("baseline"))
        same = self._controllers_identical()
        lines += [
            "",
            "The proposed controller's margins are "
            + (
                "identical in every cell (see below)."
                if same
                else "NOT identical to the baseline's in some cells (see the full table)."
            ),
        ]
        lines += ["", "## All rows", ""] + table(*self._full())
        lines += ["", "## What linear analysis cannot see", "", LIMITATIONS, ""]
        df = self._df_lines()
        if df:
            lines += ["## Describing-function look at the saturation", ""]
            lines += [df[0], ""] + [f"- {x}" for x in df[1:-1]] + ["", df[-1], ""]
        return "\n".join(lines)

    def to_html(self, plots: Sequence[str] = ()) -> str:
        """The report as a standalone HTML page; ``plots`` are image file names beside it."""

        def table(head, body):
            th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
            rows = "".join(
                "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in b) + "</tr>" for b in body
            )
            return f"<table><thead><tr>{th}</tr></thead><tbody>{rows}</tbody></table>"

        pts = "".join(
            f"<li><b>{html.escape(op)}, fault {f}</b>: {html.escape(d)}</li>"
            for (op, f), d in self.points.items()
        )
        imgs = "".join(
            f'<figure><img src="{html.escape(p)}" alt="{html.escape(p)}">'
            f"<figcaption>{html.escape(p)}</figcaption></figure>"
            for p in plots
        )
        head = "".join(f"<p>{html.escape(h)}</p>" for h in self._header())
        style = (
            "body{font-family:sans-serif;margin:1em}table{border-collapse:collapse;"
            "font-size:12px}td,th{border:1px solid #aaa;padding:2px 5px}"
            ".wrap{display:flex;gap:1em;align-items:flex-start}.plots{max-width:45%}"
            "img{max-width:100%}"
        )
        return (
            f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>Linear margin report"
            f"</title><style>{style}</style></head><body><h1>Linear margin report</h1>"
            f"{head}<h2>Operating points</h2><ul>{pts}</ul>"
            f"<div class='wrap'><div><h2>Margin matrix (baseline; GM / PM / disk margin)"
            f"</h2>{table(*self._matrix('baseline'))}<h2>All rows</h2>"
            f"{table(*self._full())}</div><div class='plots'>{imgs}</div></div>"
            f"<h2>What linear analysis cannot see</h2><p>{html.escape(LIMITATIONS)}</p>"
            + (
                "<h2>Describing-function look at the saturation</h2>"
                + "".join(f"<p>{html.escape(x)}</p>" for x in self._df_lines())
                if self.limit_cycles is not None
                else ""
            )
            + "</body></html>"
        )

    # ------------------------------------------------------------------ plots
    def plot(self, out_dir: str | Path, loops: Sequence[str] = ("tauc_Z", "tauc_M")) -> list[str]:
        """Bode and Nyquist plots of ``loops`` at each operating point, the fault states
        overlaid; returns the file names written into ``out_dir``."""
        # Figures made without pyplot: no backend is switched and nothing is shown.
        from matplotlib.figure import Figure
        from matplotlib.patches import Circle

        out_dir = Path(out_dir)
        omega = np.logspace(-4, 2, 600)
        files = []
        ops = []
        for op, _f, _lp in self.loops:
            if op not in ops:
                ops.append(op)
        for op in ops:
            slug = op.replace(" ", "_").replace("/", "").replace(".", "p")
            fig_b = Figure(figsize=(5 * len(loops), 6))
            axb = fig_b.subplots(2, len(loops), squeeze=False)
            fig_n = Figure(figsize=(5 * len(loops), 4.5))
            axn = fig_n.subplots(1, len(loops), squeeze=False)
            for j, lp in enumerate(loops):
                for (o, f, name), L in self.loops.items():
                    if o != op or name != lp:
                        continue
                    resp = frequency_response(L, omega)[0, 0]
                    lab = f"fault {f}"
                    with np.errstate(divide="ignore"):  # a loop without authority is 0
                        mag_db = 20 * np.log10(np.abs(resp))
                    axb[0, j].semilogx(omega, mag_db, label=lab)
                    axb[1, j].semilogx(omega, np.degrees(np.unwrap(np.angle(resp))), label=lab)
                    near = np.where(np.abs(resp + 1) < 6, resp, np.nan)  # the window shown
                    axn[0, j].plot(near.real, near.imag, label=lab)
                    axn[0, j].plot(
                        near.real, -near.imag, ":", color=axn[0, j].lines[-1].get_color()
                    )
                axb[0, j].axhline(0, color="k", lw=0.5)
                axb[1, j].axhline(-180, color="k", lw=0.5)
                axb[0, j].set_title(f"{op}: {_LOOP_TITLES[lp]}")
                axb[0, j].set_ylabel("|L| (dB)")
                axb[1, j].set_ylabel("phase L (deg)")
                axb[1, j].set_xlabel("frequency (rad/s)")
                axb[0, j].legend(fontsize=8)
                ax = axn[0, j]
                ax.plot([-1], [0], "r+", ms=12)
                ax.add_patch(Circle((-1, 0), 1.0, fill=False, ls="--", lw=0.5))
                ax.set_xlim(-3, 1.5)
                ax.set_ylim(-2.5, 2.5)
                ax.set_aspect("equal")
                ax.set_title(f"{op}: {_LOOP_TITLES[lp]}")
                ax.set_xlabel("Re L")
                ax.set_ylabel("Im L")
                ax.legend(fontsize=8)
            fig_b.subplots_adjust(
                left=0.08, right=0.98, top=0.94, bottom=0.08, hspace=0.25, wspace=0.25
            )
            fig_n.subplots_adjust(left=0.08, right=0.98, top=0.92, bottom=0.1, wspace=0.25)
            for fig, kind in ((fig_b, "bode"), (fig_n, "nyquist")):
                name = f"{kind}_{slug}.png"
                fig.savefig(out_dir / name, dpi=80)
                files.append(name)
        return files

    def write(self, out_dir: str | Path, *, plots: bool = True) -> dict[str, Path]:
        """Write margins.md, margins.html, margins.json (and the plots) into ``out_dir``."""
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        files = self.plot(out_dir) if plots else []
        paths = {
            "md": out_dir / "margins.md",
            "html": out_dir / "margins.html",
            "json": out_dir / "margins.json",
        }
        paths["md"].write_text(
            self.to_markdown()
            + ("\n## Plots\n\n" + "\n".join(f"![{f}]({f})" for f in files) + "\n" if files else ""),
            encoding="utf-8",
        )
        paths["html"].write_text(self.to_html(files), encoding="utf-8")
        paths["json"].write_text(self.to_json() + "\n", encoding="utf-8")
        for f in files:
            paths[f] = out_dir / f
        return paths


def margin_report(
    speeds: Sequence[float] = (0.0, 0.5, 1.0, 2.0),
    faults: Sequence[int] = (0, 1, 2),
    controllers: Sequence[str] = CONTROLLERS,
    loops: Sequence[str] | None = None,
    *,
    depth: float = 50.0,
    coriolis: str = "zero",
    surface_authority: str = "constant",
    actuator_model: str = "filter_then_saturate",
    allocation: str = "fault_tolerant",
    describing_function: bool = False,
) -> MarginReport:
    """Build the margin matrix.

    Parameters
    ----------
    speeds : sequence of float
        Surge speeds [m/s]; 0 means hover, > 0 level flight.
    faults : sequence of {0, 1, 2}
        Fault states.
    controllers : sequence of {"baseline", "proposed"}
    loops : sequence of str, optional
        Loop names from :data:`auvblocks.linear.LOOPS`; default all of them (a
        removed actuator's loop is skipped in its fault state).
    depth : float
        Depth of the operating points [m].
    coriolis, surface_authority, actuator_model, allocation :
        Model options (see :func:`auvblocks.linear.analysis_diagram`).
    describing_function : bool
        Also look for limit cycles of each actuator-command loop with its saturation
        (``ct.describing_function_response``; about 0.1 s a loop). The amplitude is
        that of the command; with ``"filter_then_saturate"`` the clipped signal is
        the filter output, whose amplitude differs by |G(jw)| (about 1 at the slow
        frequencies found).

    Returns
    -------
    MarginReport

    Raises
    ------
    TrimError
        If an operating point cannot be trimmed (the message names it).
    """
    start = time.perf_counter()
    speeds = [real(s, "speed") for s in speeds]
    if any(s < 0 for s in speeds):
        raise ParameterError(f"speeds must be >= 0 m/s, got {speeds}")
    faults = [fault_state(f) for f in faults]
    for c in controllers:
        choice(c, "controller", CONTROLLERS)
    loops = list(LOOPS) if loops is None else list(loops)
    for lp in loops:
        choice(lp, "loop", LOOPS)
    choice(coriolis, "coriolis", CORIOLIS_OPTIONS)
    choice(surface_authority, "surface_authority", SURFACE_AUTHORITY_OPTIONS)
    choice(actuator_model, "actuator_model", ACTUATOR_MODELS)
    report = MarginReport(
        rows=[],
        depth=depth,
        options={
            "coriolis": coriolis,
            "surface_authority": surface_authority,
            "actuator_model": actuator_model,
            "allocation": allocation,
        },
    )
    for speed in speeds:
        kind = "hover" if speed == 0 else "flight"
        label = _label(kind, speed)
        for f in faults:
            for c in controllers:
                d = analysis_diagram(
                    kind=kind,
                    speed=speed if speed else None,
                    depth=depth,
                    fault=f,
                    controller=c,
                    coriolis=coriolis,
                    surface_authority=surface_authority,
                    actuator_model=actuator_model,
                    allocation=allocation,
                )
                op = operating_point(d, kind, depth, speed if speed else None)
                if c == controllers[0]:
                    poles = np.linalg.eigvals(np.asarray(linearize(d, op).A))
                    report.points[(label, f)] = (
                        op.summary()
                        + f"; closed-loop poles: max Re = {poles.real.max():.3g}"
                        + (
                            " (stable)"
                            if poles.real.max() < -1e-9
                            else " (NOT asymptotically stable)"
                        )
                    )
                here = [lp for lp in loops if lp in available_loops(f)]
                for lp, L in loop_transfers(d, op, here).items():
                    report.rows.append(MarginRow(kind, speed, f, lp, c, loop_margins(L)))
                    if c == controllers[0] and L.issiso():
                        report.loops[(label, f, lp)] = L
    if describing_function:
        report.limit_cycles = _limit_cycles(report)
    report.build_time_s = time.perf_counter() - start
    return report


def _limit_cycles(report: MarginReport) -> list[dict]:
    import control as ct

    vehicle = paper_vehicle()
    limits = {"u_f": vehicle.F_lim, "u_a": vehicle.F_lim, "u_y": vehicle.M_lim}
    omega = np.logspace(-4, 2, 400)
    out = []
    for (op, f, lp), L in report.loops.items():
        if lp not in limits:
            continue
        lim = limits[lp]
        if np.max(np.abs(frequency_response(L, omega))) < 1e-9:
            continue  # a loop without authority (surface at hover) has no harmonic balance
        resp = ct.describing_function_response(
            L,
            ct.saturation_nonlinearity(lim),
            np.logspace(np.log10(lim), np.log10(lim) + 3, 120),
            omega=omega,
        )
        out.append(
            {
                "operating_point": op,
                "fault": f,
                "loop": lp,
                "limit": lim,
                "intersections": [(float(a), float(w)) for a, w in resp.intersections],
            }
        )
    return out


# ---------------------------------------------------------------------- command line


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``auvblocks margins``."""
    parser.add_argument(
        "--speed",
        type=float,
        action="append",
        default=None,
        help="surge speed [m/s]; 0 is hover; repeat for several (default: 0 0.5 1 2)",
    )
    parser.add_argument(
        "--fault",
        type=int,
        action="append",
        default=None,
        choices=(0, 1, 2),
        help="fault state delta (0 none, 1 aft, 2 surface); repeat (default: all three)",
    )
    parser.add_argument(
        "--controller",
        action="append",
        default=None,
        choices=CONTROLLERS,
        help="controller; repeat (default: both)",
    )
    parser.add_argument("--depth", type=float, default=50.0, help="depth [m] (default 50)")
    parser.add_argument(
        "--coriolis",
        choices=CORIOLIS_OPTIONS,
        default="zero",
        help="Coriolis model (default zero, as in the paper)",
    )
    parser.add_argument(
        "--surface-authority",
        choices=SURFACE_AUTHORITY_OPTIONS,
        default="constant",
        help="control-surface moment constant (paper) or growing with u^2",
    )
    parser.add_argument("--out", default="margins", help="output folder (default ./margins)")
    parser.add_argument("--no-plots", action="store_true", help="skip the Bode/Nyquist plots")
    parser.add_argument(
        "--describing-function",
        action="store_true",
        help="also look for saturation limit cycles (describing functions)",
    )


def run(args: argparse.Namespace) -> int:
    """Body of ``auvblocks margins``: build the report and write it to ``args.out``."""
    report = margin_report(
        speeds=args.speed or (0.0, 0.5, 1.0, 2.0),
        faults=args.fault or (0, 1, 2),
        controllers=args.controller or CONTROLLERS,
        depth=args.depth,
        coriolis=args.coriolis,
        surface_authority=args.surface_authority,
        describing_function=args.describing_function,
    )
    paths = report.write(args.out, plots=not args.no_plots)
    print(
        f"margin report ({len(report.rows)} rows, {report.build_time_s:.1f} s) written to "
        f"{Path(args.out)}: " + ", ".join(p.name for p in paths.values())
    )
    return 0

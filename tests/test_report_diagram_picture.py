"""The block-diagram picture: drawn from the interconnect's own maps (Graphviz or matplotlib)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from matplotlib.image import imread

import auvblocks as ab
from auvblocks.exceptions import ParameterError
from auvblocks.report import diagram_picture as dp

DIAGRAMS = {
    "hover": lambda: ab.closed_loop(),
    "flight": lambda: ab.closed_loop(speed=1.0),
    "cut_u_f": lambda: ab.break_loop(ab.closed_loop(), ["u_f"]),
    "proposed_removed_aft": lambda: ab.closed_loop(
        controller="proposed", fault="aft", remove_failed=True
    ),
}

needs_dot = pytest.mark.skipif(
    not dp.dot_available(), reason="Graphviz's dot is not installed (apt-get install graphviz)"
)


@pytest.fixture(scope="module", params=list(DIAGRAMS))
def diagram(request):
    return DIAGRAMS[request.param]()


def _connections(sys):
    """(source block, target block, signal) for every nonzero of connect_map, by hand."""
    names, outs, ins = [], [], []
    for blk in sys.syslist:
        outs += [(blk.name, lab) for lab in blk.output_labels]
        ins += [(blk.name, lab) for lab in blk.input_labels]
        names.append(blk.name)
    found = set()
    for j, k in zip(*np.nonzero(sys.connect_map), strict=True):
        (src, out_label), (dst, in_label) = outs[k], ins[j]
        assert out_label == in_label and sys.connect_map[j, k] == 1  # wired by name
        found.add((src, dst, out_label))
    return found


_EDGE = re.compile(r'^\s*"?([\w]+)"?\s*->\s*"?([\w]+)"?\s*\[(.*)\]\s*$')


def _attr(attrs: str, key: str) -> str:
    m = re.search(rf'\b{key}="((?:[^"\\]|\\.)*)"', attrs) or re.search(rf"\b{key}=(\S+)", attrs)
    assert m, f"no {key} in {attrs}"
    return m.group(1).replace("\\n", "\n")


def _dot_edges(source: str) -> dict[tuple[str, str], tuple[str, str]]:
    edges = {}
    for line in source.splitlines():
        m = _EDGE.match(line)
        if m:
            key = (m.group(1), m.group(2))
            assert key not in edges, f"two edges {key}"
            edges[key] = (_attr(m.group(3), "label"), _attr(m.group(3), "tooltip"))
    return edges


def _covers(label: str, signal: str, order: list[str]) -> bool:
    """Whether ``label`` names ``signal``, literally or inside a ``first..last (n)`` run."""
    for line in label.split("\n"):
        if signal in [s.strip() for s in line.split(",")]:
            return True
        m = re.fullmatch(r"(\S+)\.\.(\S+) \((\d+)\)", line)
        if m:
            a, b = order.index(m.group(1)), order.index(m.group(2))
            assert b - a + 1 == int(m.group(3)), f"run {line!r} miscounted"
            if a <= order.index(signal) <= b:
                return True
    return False


def test_every_connection_is_an_edge_label(diagram):
    pytest.importorskip("graphviz")
    edges = _dot_edges(dp.diagram_graph(diagram).source)
    conns = _connections(diagram)
    blocks = {b.name: b for b in diagram.syslist}
    pairs = {(s, d) for s, d, _ in conns}
    block_edges = {k for k in edges if not k[0].startswith(dp.INPUT_NODE_PREFIX)}
    assert block_edges == pairs, "one edge per connected block pair, and no other"
    for src, dst, sig in conns:
        label, tooltip = edges[(src, dst)]
        assert sig in tooltip.split(", ")
        assert _covers(label, sig, list(blocks[src].output_labels)), (src, dst, sig, label)
    for (src, dst), (_, tooltip) in edges.items():
        if not src.startswith(dp.INPUT_NODE_PREFIX):
            assert set(tooltip.split(", ")) == {s for a, b, s in conns if (a, b) == (src, dst)}


def test_external_inputs_are_terminal_nodes(diagram):
    pytest.importorskip("graphviz")
    edges = _dot_edges(dp.diagram_graph(diagram).source)
    fed = {}
    for (src, dst), (_, tooltip) in edges.items():
        if src.startswith(dp.INPUT_NODE_PREFIX):
            for name in tooltip.split(", "):
                fed.setdefault(name, set()).add(dst)
    owners = [b.name for b in diagram.syslist for _ in b.input_labels]
    for e, name in enumerate(diagram.input_labels):
        readers = {owners[j] for j in np.flatnonzero(diagram.input_map[:, e])}
        assert fed.get(name, set()) == readers, name
    summary = dict(dp.output_summary(diagram))
    assert sum(len(v) for v in summary.values()) == diagram.noutputs


def test_the_flight_loop_draws_its_main_thruster():
    edges = {(e.source, e.target): e for e in dp.diagram_edges(ab.closed_loop(speed=1.0))}
    assert edges[("main_thruster", "actuator_map")].signals == ("X_main",)
    assert edges[("plant", "main_thruster")].signals == ("u",)
    assert ("main_thruster", "actuator_map") not in {
        (e.source, e.target) for e in dp.diagram_edges(ab.closed_loop())
    }


def test_a_cut_signal_enters_as_an_input():
    cut = ab.break_loop(ab.closed_loop(), ["u_f"])
    edges = {(e.source, e.target): e for e in dp.diagram_edges(cut)}
    assert ("allocation", "act_f") not in edges
    assert edges[(dp.INPUT_NODE_PREFIX + "u_f_in", "act_f")].signals == ("u_f_in",)
    assert "u_f" in dict(dp.output_summary(cut))["allocation"]


def test_long_groups_are_abbreviated():
    plant = ab.closed_loop().syslist[-3]
    assert plant.name == "plant"
    assert dp.abbreviate_signals(plant.output_labels) == "x..r (12)"
    assert dp.abbreviate_signals(["tauc_Z", "tauc_M"]) == "tauc_Z, tauc_M"
    taus = [f"tau_{a}" for a in "XYZKMN"]
    assert dp.abbreviate_signals(taus) == "tau_X..tau_N (6)"
    assert dp.abbreviate_signals(["a", "b_c", "d_e_f", "g_h"]).count("\n") == 0


def test_the_matplotlib_fallback_writes_a_png(tmp_path, diagram):
    out = tmp_path / "diagram.png"
    pic = dp.draw_diagram(diagram, out, engine="matplotlib")
    assert pic.engine == "matplotlib" and pic.path == out and pic.figure is not None
    img = imread(out)
    assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 600
    assert img.std() > 0.01  # not blank
    texts = {t.get_text() for t in pic.figure.axes[0].texts}
    for edge in dp.diagram_edges(diagram):
        assert edge.label in texts


def test_auto_falls_back_to_matplotlib_without_dot(tmp_path, monkeypatch):
    monkeypatch.setattr(dp.shutil, "which", lambda name: None)
    pic = dp.draw_diagram(ab.closed_loop(), tmp_path / "d.png")
    assert pic.engine == "matplotlib"
    with pytest.raises(ParameterError, match="dot"):
        dp.draw_diagram(ab.closed_loop(), engine="graphviz")


@needs_dot
@pytest.mark.parametrize("suffix", [".png", ".svg"])
def test_graphviz_renders(tmp_path, diagram, suffix):
    out = tmp_path / f"diagram{suffix}"
    pic = dp.draw_diagram(diagram, out)
    assert pic.engine == "graphviz" and pic.graph is not None
    if suffix == ".png":
        img = imread(out)
        assert img.ndim == 3 and img.shape[1] > 600
    else:
        text = out.read_text()
        assert "<svg" in text
        for edge in dp.diagram_edges(diagram):
            assert f">{edge.label.split(chr(10))[0]}<" in text.replace("&#45;", "-")


def test_bad_arguments_are_errors(tmp_path):
    with pytest.raises(ParameterError, match="engine"):
        dp.draw_diagram(ab.closed_loop(), engine="tikz")
    with pytest.raises(ParameterError, match="format"):
        dp.draw_diagram(ab.closed_loop(), tmp_path / "d.gif", engine="matplotlib")
    with pytest.raises(ParameterError, match="InterconnectedSystem"):
        dp.diagram_edges(ab.closed_loop().syslist[0])

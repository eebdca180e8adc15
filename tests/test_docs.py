"""The documentation sources, checked without building the site (``docs/build DIR`` builds it).

- every name in ``auvblocks.__all__`` is in the API reference, either named in an autodoc
  directive of ``docs/api.md`` or covered by its ``automodule:: auvblocks`` with ``:members:``;
- the getting-started page repeats the README's set-up commands verbatim;
- every study under ``analysis/`` is included in the site;
- nothing in the repository's documentation, studies, notebooks or package points outside the
  repository (no ``shared/`` paths);
- every ``auvblocks.x.y`` the pages name exists, and the Python blocks of every user-guide
  page run (blocks fenced as ``{code-block} python`` are shown, not run: they need a Dask
  scheduler or the like).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import auvblocks

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
API = DOCS / "api.md"

#: Where the repository must not refer to files outside itself.
SELF_CONTAINED = ("README.md", "analysis", "notebooks", "docs", "auvblocks")
OUTSIDE = "shared/"


def _directives(text: str) -> list[tuple[str, str, dict[str, str]]]:
    """(directive, argument, options) of every reST directive in ``text``."""
    found = []
    lines = text.splitlines()
    for i, line in enumerate(lines):
        m = re.match(r"\s*\.\. ([\w:-]+):: *(\S*)", line)
        if not m:
            continue
        options = {}
        for opt in lines[i + 1 :]:
            o = re.match(r"\s+:([\w-]+):\s*(.*)", opt)
            if not o:
                break
            options[o.group(1)] = o.group(2).strip()
        found.append((m.group(1), m.group(2), options))
    return found


def test_every_public_name_is_in_the_api_reference():
    directives = _directives(API.read_text(encoding="utf-8"))
    explicit = {arg for name, arg, _ in directives if name.startswith("auto")}
    package = [
        opts for name, arg, opts in directives if name == "automodule" and arg == "auvblocks"
    ]
    assert package, "docs/api.md must document the package with automodule:: auvblocks"
    opts = package[0]
    assert "members" in opts and not opts["members"], (
        "automodule:: auvblocks needs a bare :members: (every name of __all__)"
    )
    excluded = {n.strip() for n in opts.get("exclude-members", "").split(",") if n.strip()}
    missing = []
    for name in auvblocks.__all__:
        # autodoc's :members: follows __all__ but leaves out dunder names and exclusions
        by_members = not (name.startswith("__") or name in excluded)
        if not by_members and f"auvblocks.{name}" not in explicit:
            missing.append(name)
    assert not missing, f"names of auvblocks.__all__ missing from docs/api.md: {missing}"


def test_api_reference_lists_importable_modules():
    text = API.read_text(encoding="utf-8")
    block = text.split(".. autosummary::", 1)[1]
    modules = re.findall(r"^\s+(auvblocks(?:\.\w+)+)\s*$", block, flags=re.M)
    assert modules, "docs/api.md lists no modules"
    import importlib

    for mod in modules:
        importlib.import_module(mod)


def _fenced(text: str, lang: str = "bash") -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", text, flags=re.S)


def test_getting_started_repeats_the_readme_commands():
    readme = _fenced((ROOT / "README.md").read_text(encoding="utf-8"))[:2]
    page = _fenced((DOCS / "getting-started.md").read_text(encoding="utf-8"))
    assert len(readme) == 2
    for cmd in readme:
        assert cmd in page, f"getting-started.md lacks the README command {cmd.strip()!r}"
    assert any("docs/build DIR" in block for block in page)


def test_every_study_is_included():
    included = set()
    for stub in (DOCS / "studies").glob("*.md"):
        for target in re.findall(r"```\{include\}\s+(\S+)", stub.read_text(encoding="utf-8")):
            included.add((stub.parent / target).resolve())
    studies = set((ROOT / "analysis").glob("*.md")) | {
        p
        for p in (ROOT / "analysis").glob("*/*.md")
        if p.parent.name != "out"  # run output
    }
    missing = sorted(str(p.relative_to(ROOT)) for p in studies if p.resolve() not in included)
    assert not missing, f"studies not included under docs/studies/: {missing}"


def _files(top: Path):
    if top.is_file():
        yield top
        return
    for path in sorted(top.rglob("*")):
        parts = path.relative_to(ROOT).parts
        if (
            path.is_file()
            and not path.is_symlink()
            and "generated" not in parts
            and "__pycache__" not in parts
            and ".ipynb_checkpoints" not in parts
        ):
            yield path


@pytest.mark.parametrize("top", SELF_CONTAINED)
def test_nothing_points_outside_the_repository(top):
    offenders = []
    for path in _files(ROOT / top):
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:  # images and other binary files
            continue
        for n, line in enumerate(text.splitlines(), 1):
            if OUTSIDE in line:
                offenders.append(f"{path.relative_to(ROOT)}:{n}")
    assert not offenders, f"{OUTSIDE!r} found in: {offenders}"


def _resolve(dotted: str) -> object:
    """The object a dotted ``auvblocks...`` name refers to (module, then attributes)."""
    import importlib

    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for attr in parts[cut:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(dotted)


def _prose_pages() -> list[Path]:
    return [*DOCS.glob("*.md"), *DOCS.glob("guide/*.md"), ROOT / "README.md"]


def test_every_named_auvblocks_object_exists():
    """Every ``auvblocks.x.y`` in a MyST role or an inline code span of the docs resolves.

    The site builds without nitpicky references, so a renamed module would otherwise go
    unnoticed (the user guide named ``auvblocks.sweep`` and ``auvblocks.fused`` long after
    they became ``auvblocks.campaign`` and ``auvblocks.sim.compiled``).
    """
    pattern = re.compile(r"`~?(auvblocks(?:\.\w+)+)`")
    missing = []
    for page in _prose_pages():
        for name in sorted(set(pattern.findall(page.read_text()))):
            try:
                _resolve(name)
            except (ImportError, AttributeError):
                missing.append(f"{page.relative_to(ROOT)}: {name}")
    assert not missing, missing


@pytest.mark.slow
@pytest.mark.parametrize("page", sorted(p.name for p in DOCS.glob("guide/*.md")))
def test_guide_code_runs(page, tmp_path):
    """The Python blocks of a user-guide page run, in order, as one script in a fresh process
    (a campaign's process pool needs a file with a ``__main__`` guard, as the guide says)."""
    import subprocess
    import sys
    import textwrap

    blocks = re.findall(r"```python\n(.*?)```", (DOCS / "guide" / page).read_text(), re.S)
    if not blocks:
        pytest.skip("no Python blocks")
    body = textwrap.indent("\n".join(blocks), "    ")
    script = tmp_path / "guide.py"
    script.write_text(f"if __name__ == '__main__':\n{body}\n    print('done')\n")
    proc = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
        env={**__import__("os").environ, "MPLBACKEND": "Agg"},
    )
    assert proc.returncode == 0 and proc.stdout.rstrip().endswith("done"), proc.stderr[-3000:]

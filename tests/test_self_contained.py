"""The repository is self-contained: nothing a user reads (README, docs, CLI help, docstrings and
comments of the package, the analysis scripts, the run configs, the tests) names a path outside
it, and the model document that they point to exists with the parts they cite."""

import re
from pathlib import Path

from click.testing import CliRunner

ROOT = Path(__file__).resolve().parents[1]
READ_BY_USERS = ["README.md", "pyproject.toml", "docs/**/*.md", "coarsen/**/*.py",
                 "analysis/**/*.py", "runs/**/*.toml", "tests/**/*.py", "tests/data/*.sh",
                 "tests/data/*.toml", ".ci/run"]

# pieces joined here so that this file does not match itself
OUTSIDE = [
    re.compile(r"\bshared" + "/"),                      # the steering folder beside the repo
    re.compile("/" + r"work/"),                         # absolute paths of this machine
    re.compile(r"(?<![\w.])/(?:root|home)" + "/"),
    re.compile(r"\b(?:MODEL|LAYOUT|brief)\." + "md"),   # documents that live outside
]
RELATIVE = re.compile(r"(?:\.\./)+[\w.\-/]*")


def user_files():
    seen = []
    for pattern in READ_BY_USERS:
        for p in sorted(ROOT.glob(pattern)):
            if p.is_file() and p not in seen and "__pycache__" not in p.parts:
                seen.append(p)
    return seen


def outside_references(text: str, where: Path) -> list[str]:
    found = [m.group(0) for rx in OUTSIDE for m in rx.finditer(text)]
    for m in RELATIVE.finditer(text):
        target = (where.parent / m.group(0)).resolve()
        if ROOT not in target.parents and target != ROOT:
            found.append(m.group(0))
    return found


def test_the_checker_finds_what_it_should():
    here = ROOT / "coarsen" / "x.py"
    assert outside_references("see shared" "/spec/MODEL" ".md part B", here)
    assert outside_references("at /" "work/main/runs", here)
    assert outside_references('file = "../../elsewhere.h5"', here)
    assert not outside_references('file = "../study_out/x.h5"', here)  # the repo's own folder
    assert not outside_references("docs/model.md part A, (A2)", here)


def test_no_user_facing_file_points_outside_the_repository():
    files = [p for p in user_files() if p != Path(__file__).resolve()]
    assert len(files) > 30  # the globs found the tree
    bad = {}
    for p in files:
        refs = outside_references(p.read_text(errors="replace"), p)
        if refs:
            bad[str(p.relative_to(ROOT))] = sorted(set(refs))
    assert not bad, f"paths outside the repository: {bad}"


def _all_help():
    from coarsen.cli import main

    runner = CliRunner()
    texts = {"coarsen": runner.invoke(main, ["--help"]).output}
    for name in main.list_commands(None):
        res = runner.invoke(main, [name, "--help"])
        assert res.exit_code == 0, (name, res.output)
        texts[f"coarsen {name}"] = res.output
    return texts


def test_cli_help_points_only_inside_and_to_the_model_document():
    texts = _all_help()
    assert {"coarsen run", "coarsen plot", "coarsen similarity", "coarsen predict"} <= set(texts)
    for name, text in texts.items():
        assert not outside_references(text, ROOT / "README.md"), name
    assert "docs/model.md" in texts["coarsen"]
    assert "docs/model.md" in texts["coarsen similarity"]


def test_the_model_document_has_the_parts_and_equations_that_are_cited():
    doc = (ROOT / "docs" / "model.md").read_text()
    for part in ("## A.", "## B.", "## C."):
        assert part in doc
    for label in ("(A1)", "(A2)", "(B1)", "(B2)", "(B3)", "(B4)"):
        assert label in doc
    assert "O'Kiely, Box, Kodio, Whiteley & Vella" in doc
    assert "docs/model.md" in (ROOT / "README.md").read_text()
    cited = set()
    for p in user_files():
        cited |= set(re.findall(r"docs/model\.md,? parts? ([ABC])", p.read_text(errors="replace")))
        cited |= set(re.findall(r"docs/model\.md \(([AB]\d)\)", p.read_text(errors="replace")))
    for c in cited:
        assert (f"## {c}." in doc) if len(c) == 1 else (f"({c})" in doc), c

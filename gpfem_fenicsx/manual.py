"""The generated parts of the manual: ``docs/keys.md`` and the README's tables.

``gpfem docs`` writes them; ``gpfem docs --check`` (and a test) fails when one is stale.  The
key reference comes from the schema (``case.keys``), the README's table of cases from the
case scripts and the run times stored by ``gpfem bench cases`` (``references/cases.json``),
its footing table from ``references/headline.json`` (``gpfem bench references``).
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
KEYS = ROOT / "docs" / "keys.md"
#: the pages with the footing's generated table (``bench.references.readme_with_block``)
FOOTING_PAGES = (README, ROOT / "docs" / "remeshing.md")
CASES_START = "<!-- generated from the case scripts and references/cases.json: cases -->"
CASES_END = "<!-- end of generated cases -->"


def cases_block() -> str:
    """The README's table: each case, what it is, its measured run time, its plots."""
    from gpfem_fenicsx.bench.cases import duration, stored_cases, stored_machine
    from gpfem_fenicsx.case import list_cases, load_case
    from gpfem_fenicsx.case.loader import PACKAGE_CASES

    stored = stored_cases()
    lines = [CASES_START, "",
             f"| case | what | run time (1 rank, {stored_machine()}) | plots |",
             "|---|---|---|---|"]  # fmt: skip
    for name, script in list_cases([PACKAGE_CASES]).items():
        what = load_case(str(script)).case.description.replace("|", "/")
        entry = stored.get(name)
        time = duration(entry["wall_time"]) if entry else "not measured"
        plots = ", ".join(p.removesuffix(".png") for p in entry["plots"]) if entry else ""
        lines.append(f"| `{name}` | {what} | {time} | {plots} |")
    return "\n".join([*lines, "", CASES_END])


def _replace(text: str, start: str, end: str, block: str) -> str:
    if start not in text or end not in text:
        return text
    a, b = text.index(start), text.index(end) + len(end)
    return text[:a] + block + text[b:]


def generated() -> dict[Path, str]:
    """Each generated file and the text it should have now."""
    from gpfem_fenicsx.bench.references import readme_with_block
    from gpfem_fenicsx.case.keys import key_reference

    out = {KEYS: key_reference()}
    for page in FOOTING_PAGES:
        text = page.read_text(encoding="utf-8")
        if "references/headline.json: footing" in text:
            text = readme_with_block(text)
        out[page] = text
    out[README] = _replace(out[README], CASES_START, CASES_END, cases_block())
    return out


def stale() -> list[Path]:
    """The generated files that differ from what they should be."""
    return [path for path, text in generated().items()
            if not path.is_file() or path.read_text(encoding="utf-8") != text]  # fmt: skip


def write() -> list[Path]:
    """Write the stale generated files; returns them."""
    changed = stale()
    texts = generated()
    for path in changed:
        path.write_text(texts[path], encoding="utf-8")
    return changed

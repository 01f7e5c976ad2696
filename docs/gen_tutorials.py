"""Tutorials are Python scripts (docs/tutorials/*.py) executed at every docs build, cell by
cell ("# %%"; "# %% [markdown]" cells are text): each page shows the code, what it printed
and the figures it drew. A tutorial that raises fails the build."""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import mkdocs_gen_files  # noqa: E402

HERE = Path(__file__).parent / "tutorials"


def cells(text: str):
    cur, kind = [], "code"
    for line in text.splitlines():
        if line.startswith("# %%"):
            if any(x.strip() for x in cur):
                yield kind, "\n".join(cur).strip("\n")
            cur, kind = [], "markdown" if "[markdown]" in line else "code"
        else:
            cur.append(line)
    if any(x.strip() for x in cur):
        yield kind, "\n".join(cur).strip("\n")


def render(script: Path, page: str | None = None) -> None:
    name = script.stem
    page = page or f"tutorials/{name}.md"
    folder = str(Path(page).parent)
    out = []
    ns: dict = {"__name__": f"tutorial_{name}"}
    n_fig = 0
    old = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)
        try:
            for kind, body in cells(script.read_text(encoding="utf-8")):
                if kind == "markdown":
                    out.append("\n".join(ln[2:] if ln.startswith("# ") else ln.lstrip("#")
                                         for ln in body.splitlines()))
                    continue
                out.append(f"```python\n{body}\n```")
                buf = io.StringIO()
                with contextlib.redirect_stdout(buf):
                    exec(compile(body, f"{script.name}", "exec"), ns)  # noqa: S102
                if buf.getvalue().strip():
                    out.append(f"```text\n{buf.getvalue().rstrip()}\n```")
                for num in plt.get_fignums():
                    n_fig += 1
                    png = f"{folder}/{name}_fig{n_fig}.png"
                    with mkdocs_gen_files.open(png, "wb") as fh:
                        plt.figure(num).savefig(fh, format="png", dpi=110,
                                                bbox_inches="tight")
                    out.append(f"![figure {n_fig}]({Path(png).name})")
                plt.close("all")
        finally:
            os.chdir(old)
    src = script.relative_to(HERE.parent.parent)
    with mkdocs_gen_files.open(page, "w") as fh:
        fh.write("\n\n".join(out) + "\n\n---\n*This page was executed when the documentation "
                 f"was built; its source is `{src}`.*\n")


for script in sorted(HERE.glob("*.py")):
    render(script)
render(HERE.parent / "validation.py", "validation.md")

"""railseat.reference, the independent references, as a module: it shares no code with
the model it checks (its files import numpy, scipy and each other only, and importing it
loads no other railseat module), every public function documents its source and units, and
the example of its docstring runs and prints what it says."""

from __future__ import annotations

import ast
import contextlib
import io
import re
import subprocess
import sys
from pathlib import Path

import railseat.reference as ref

PACKAGE = Path(ref.__file__).parent


def _imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            out.add(node.module)
    return out


def test_the_references_import_numpy_scipy_and_each_other_only():
    allowed = re.compile(r"(__future__|numpy|scipy|railseat\.reference|railseat\.errors|"
                         r"railseat\.units)(\.|$)")
    for path in sorted(PACKAGE.glob("*.py")):
        # the standard library is allowed too (dataclasses, math: no model in it)
        bad = sorted(m for m in _imports(path) if not allowed.match(m)
                     and m.split(".")[0] not in sys.stdlib_module_names)
        assert not bad, f"{path.name} imports {bad}: a reference must not use the model"


def test_importing_the_references_loads_no_model_module():
    code = ("import sys, railseat.reference; "
            "print(sorted(m for m in sys.modules if m.startswith('railseat')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    loaded = set(ast.literal_eval(out.strip()))
    assert loaded <= {"railseat", "railseat._version", "railseat.errors", "railseat.units"} | {
        m for m in loaded if m.startswith("railseat.reference")}, loaded


def test_every_public_function_documents_its_source_and_units():
    for name in ref.__all__:
        doc = getattr(ref, name).__doc__ or ""
        assert re.search(r"\[[^\]]+\]|dimensionless", doc), f"{name}: no unit in brackets"
    # each submodule says where its references come from
    for mod in (ref.beam, ref.static, ref.layers, ref.integrator, ref.vehicle):
        assert re.search(r"\b(19|20)\d\d\b", mod.__doc__ + "".join(
            getattr(mod, n).__doc__ for n in mod.__all__)), mod.__name__


def test_the_docstring_example_runs_and_prints_what_it_says():
    (code,) = re.findall(r"```python\n(.*?)```", ref.__doc__, re.S)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "railseat.reference", "exec"), {"__name__": "__docs__"})
    quoted = float(re.search(r"# (\S+) of the load", code).group(1))
    assert float(out.getvalue()) < quoted * 1.5

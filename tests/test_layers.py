"""The pipeline's layers (docs/how-it-works.md): the import-linter contract in pyproject.toml holds, and no
module of the tree imports itself by way of others (no loop in the module graph).

Both read the tree this file sits in (a subprocess with the repository first on PYTHONPATH), not
whatever copy of the package is installed. Imports inside functions count: grimp, which
import-linter builds its graph with, reads every import statement of a module.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("cli", "radiosity", "raytrace")


def _run(code: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)


def _graph_edges() -> dict:
    """{module: [modules it imports]} of the three packages, from grimp, in this tree."""
    out = _run(f"""
        import json, grimp, radiosity
        assert radiosity.__file__.startswith({str(ROOT)!r}), radiosity.__file__
        g = grimp.build_graph(*{PACKAGES!r}, cache_dir=None)
        print(json.dumps({{m: sorted(g.find_modules_directly_imported_by(m)) for m in g.modules}}))
    """)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def strongly_connected(edges: dict) -> list:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, on, stack, comps, counter = {}, {}, set(), [], [], [0]
    for root in sorted(edges):
        if root in index:
            continue
        work = [(root, iter(edges.get(root, ())))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(edges.get(w, ()))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        comps.append(sorted(comp))
    return comps


def test_strongly_connected_finds_a_loop_and_only_loops():
    """The loop finder against hand-made graphs: a 3-cycle with a tail, a self-contained pair, a
    chain (no loop)."""
    edges = {"a": ["b"], "b": ["c"], "c": ["a", "d"], "d": [], "x": ["y"], "y": ["x"], "p": ["q"], "q": []}
    assert sorted(strongly_connected(edges)) == [["a", "b", "c"], ["x", "y"]]
    assert strongly_connected({"p": ["q"], "q": ["r"], "r": []}) == []


def test_no_module_loop_in_the_tree():
    """No strongly connected component of more than one module in cli, radiosity, raytrace
    (packages' __init__ modules included, imports inside functions included)."""
    edges = _graph_edges()
    assert "radiosity.scene" in edges and "radiosity.scene.load" in edges["radiosity.scene"]  # __init__s are nodes
    assert "radiosity.scene.table" in edges["radiosity.scene.medium"]  # a function-level import counted
    assert strongly_connected(edges) == []


def test_import_contract_holds():
    """`lint-imports` (import-linter, the contract in pyproject.toml) keeps both contracts."""
    out = _run("""
        import sys
        from importlinter.cli import lint_imports
        sys.exit(lint_imports(config_filename="pyproject.toml", no_cache=True))
    """)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert "Contracts: 2 kept, 0 broken." in out.stdout


def test_the_contract_counts_imports_inside_functions(tmp_path):
    """import-linter refuses an upward import written inside a function: a two-layer contract
    on a made-up package whose lower layer imports the upper one in a function body."""
    pkg = tmp_path / "layerdemo"
    (pkg / "low").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "top.py").write_text("")
    (pkg / "low" / "__init__.py").write_text("")
    (pkg / "low" / "up.py").write_text("def f():\n    from layerdemo import top\n    return top\n")
    (tmp_path / "pyproject.toml").write_text(textwrap.dedent("""
        [tool.importlinter]
        root_packages = ["layerdemo"]
        [[tool.importlinter.contracts]]
        name = "layers"
        type = "layers"
        layers = ["layerdemo.top", "layerdemo.low"]
    """))
    code = f"""
        import sys
        sys.path.insert(0, {str(tmp_path)!r})
        from importlinter.cli import lint_imports
        sys.exit(lint_imports(config_filename={str(tmp_path / "pyproject.toml")!r}, no_cache=True))
    """
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode != 0 and "layerdemo.low.up -> layerdemo.top" in out.stdout, out.stdout[-2000:]


def test_the_contract_ignores_no_import():
    """The layers contract has no ignored imports (the annual path's three went with issue 20's
    part B): no upward import can hide there."""
    import tomllib

    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    for contract in config["contracts"]:
        assert not contract.get("ignored_imports") and not contract.get("ignore_imports"), contract["name"]

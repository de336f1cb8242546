"""The tree's seams (issue 10), read independently of the code: no import cycle, no private name
used outside its module, each schema string defined in one module, and documents parsed only by
their contracts (egg/contracts). An AST reader of the source, not an import of it."""

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("egg", "fab", "machines", "deploy_assist")
#: modules allowed to parse JSON themselves, and why
JSON_READERS = {
    "egg.files": "the generic JSON reader the contracts use",
    "egg.outputs": "the output folder's own manifest",
    "machines.spool": "its own spool queue file, which no other stage reads",
}


def modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for file in (ROOT / pkg).rglob("*.py"):
            name = ".".join(file.relative_to(ROOT).with_suffix("").parts)
            out[name.removesuffix(".__init__")] = file
    return out


MODULES = modules()


def imports(name: str, file: Path):
    """(target module, imported name or None, line) of every import, function-level ones too."""
    package = name if file.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(file.read_text())):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, None, node.lineno
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")[: len(package.split(".")) - node.level + 1] if node.level else []
            target = ".".join(base + ([node.module] if node.module else []))
            for alias in node.names:
                yield target, alias.name, node.lineno


def graph() -> dict[str, set[str]]:
    edges = {m: set() for m in MODULES}
    for name, file in MODULES.items():
        for target, item, _ in imports(name, file):
            full = f"{target}.{item}" if item else target
            if full in MODULES:
                edges[name].add(full)
            elif target in MODULES:
                edges[name].add(target)
    return edges


def test_no_import_cycles():
    edges, cycles = graph(), []
    state: dict[str, int] = {}

    def visit(node, path):
        state[node] = 1
        for nxt in sorted(edges[node]):
            if state.get(nxt) == 1:
                cycles.append(path[path.index(nxt):] + [nxt] if nxt in path else [node, nxt])
            elif nxt not in state:
                visit(nxt, path + [nxt])
        state[node] = 2

    for start in sorted(edges):
        if start not in state:
            visit(start, [start])
    assert cycles == []


#: underscore names that are public, documented APIs of the standard library
PUBLIC_UNDERSCORE = {"os._exit"}  # the way a forked child ends (the os module's documentation)


def test_no_private_name_crosses_a_module():
    crossing = []
    for name, file in MODULES.items():
        for target, item, line in imports(name, file):
            if item and item.startswith("_") and not item.startswith("__") and target != name:
                crossing.append(f"{name}:{line} imports {target}.{item}")
        for node in ast.walk(ast.parse(file.read_text())):
            if (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
                    and isinstance(node.value, ast.Name) and node.value.id not in ("self", "cls")
                    and f"{node.value.id}.{node.attr}" not in PUBLIC_UNDERSCORE):
                crossing.append(f"{name}:{node.lineno} uses {node.value.id}.{node.attr}")
    assert crossing == []


def test_each_schema_is_defined_in_one_module_and_read_by_its_contract():
    owners: dict[str, set[str]] = {}
    readers = []
    for name, file in MODULES.items():
        text = file.read_text()
        for schema in set(re.findall(r"[\"'](egg\.[a-z]+/\d+)[\"']", text)):
            owners.setdefault(schema, set()).add(name)
        if not name.startswith("egg.contracts") and name not in JSON_READERS:
            readers += [f"{name}:{i}" for i, line in enumerate(text.splitlines(), 1)
                        if re.search(r"\bjson\.loads?\(|\bread_json\(", line)]
    assert {s: sorted(m) for s, m in owners.items() if len(m) > 1} == {}
    for schema in ("egg.design/1", "egg.sim/1", "egg.fab/1", "egg.vectorjob/1", "egg.modules/1", "egg.check/1",
                   "egg.camera/1", "egg.deploy/1", "egg.tags/1", "egg.streamjournal/1"):
        assert owners.get(schema, set()) and all(m.startswith("egg.contracts.") for m in owners[schema]), schema
    assert readers == []

"""The package's imports: no import circle (a function-level import counts too), and the cheap
modules stay cheap (no numba)."""
import ast
import os
import subprocess
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = os.path.join(REPO, 'arm_selforg')


def _modules() -> dict[str, str]:
    """Dotted module name -> file, for every module of the package."""
    out = {}
    for folder, _, files in os.walk(PACKAGE):
        for name in files:
            if name.endswith('.py'):
                path = os.path.join(folder, name)
                dotted = os.path.relpath(path, REPO)[:-3].replace(os.sep, '.')
                out[dotted.removesuffix('.__init__')] = path
    return out


def _imports(modules: dict[str, str]) -> dict[str, set]:
    """Module -> the package's modules it imports anywhere (module level or in a function)."""
    def known(name):
        while name not in modules:
            name = name.rpartition('.')[0]
        return name

    graph = {}
    for module, path in modules.items():
        package = module if path.endswith('__init__.py') else module.rpartition('.')[0]
        out = set()
        with open(path, encoding='utf-8') as fh:
            tree = ast.parse(fh.read())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                parts = package.split('.')
                base = '.'.join(parts[:len(parts) - node.level + 1]) if node.level else ''
                source = '.'.join(p for p in (base, node.module) if p)
                if source.split('.')[0] == 'arm_selforg':
                    out.update(known(f'{source}.{a.name}' if f'{source}.{a.name}' in modules
                                     else source) for a in node.names)
            elif isinstance(node, ast.Import):
                out.update(known(a.name) for a in node.names
                           if a.name.split('.')[0] == 'arm_selforg')
        out.discard(module)
        graph[module] = out
    return graph


def _circles(graph: dict[str, set]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = []
            while not part or part[-1] != v:
                part.append(stack.pop())
                on.discard(part[-1])
            if len(part) > 1:
                found.append(sorted(part))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_no_import_circle():
    assert _circles(_imports(_modules())) == []


def _run(code: str) -> str:
    return subprocess.run([sys.executable, '-c', code], cwd=REPO, capture_output=True,
                          text=True, check=True, timeout=120).stdout.strip()


@pytest.mark.parametrize('module', ['arm_selforg.core.params', 'arm_selforg.core.names',
                                    'arm_selforg.core.paths'])
def test_data_modules_import_no_numba(module):
    assert _run(f'import sys, {module}; print("numba" in sys.modules)') == 'False'

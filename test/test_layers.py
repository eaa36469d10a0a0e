"""The package's layers (docs/ARCHITECTURE.md): no import circle (a function-level import
counts too), no upward import, and the cheap modules stay cheap (no numba, no ROS)."""
import ast
import os
import subprocess
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = os.path.join(REPO, 'arm_selforg')

LAYERS = {
    'core': set(),
    'figures': set(),
    'bag': set(),
    'stats': {'core'},
    'graph': {'core'},
    'plant': {'core', 'graph'},
    'nodes': {'core', 'graph', 'bag', 'plant'},
    'analysis': {'core', 'graph', 'bag', 'nodes', 'figures'},
    'experiments': {'core', 'graph', 'plant', 'figures', 'stats'},
    'cli': {'core'},
    '__main__': {'cli'},
}
"""Subpackage (or top-level module) -> the others it may import (docs/ARCHITECTURE.md)."""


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


def test_no_import_runs_up_the_layers():
    def layer(module):
        return module.split('.')[1]

    wrong = sorted(f'{m} -> {t}' for m, targets in _imports(_modules()).items()
                   for t in targets if layer(m) in LAYERS and layer(t) in LAYERS
                   and layer(t) != layer(m) and layer(t) not in LAYERS[layer(m)])
    assert wrong == []


def _run(code: str) -> str:
    return subprocess.run([sys.executable, '-c', code], cwd=REPO, capture_output=True,
                          text=True, check=True, timeout=120).stdout.strip()


@pytest.mark.parametrize('module', ['arm_selforg.core.params', 'arm_selforg.core.names',
                                    'arm_selforg.core.paths'])
def test_data_modules_import_no_numba(module):
    assert _run(f'import sys, {module}; print("numba" in sys.modules)') == 'False'


BLOCK_ROS = '''
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('rclpy', 'rosidl_runtime_py'):
            raise ImportError('blocked: ' + name)
sys.meta_path.insert(0, Block())
'''


def test_bag_reads_and_writes_mcap_without_ros(tmp_path):
    """Every module of bag/ with rclpy blocked: a bag written and read back, and nothing of
    ROS or of the rest of the package imported."""
    path = str(tmp_path / 'b')
    out = _run(BLOCK_ROS + f'''
import importlib, pkgutil
import arm_selforg.bag as bag
for info in pkgutil.iter_modules(bag.__path__):
    importlib.import_module('arm_selforg.bag.' + info.name)
from arm_selforg.bag import BagReader, BagWriter
with BagWriter({path!r}) as w:
    w.add_topic('/chatter', 'std_msgs/msg/String')
    w.write('/chatter', b'\\x00\\x01\\x00\\x00\\x03\\x00\\x00\\x00hi\\x00', 1)
n = sum(1 for _ in BagReader({path!r}).messages())
names = [m for m in sys.modules if m.startswith(('arm_selforg.', 'rclpy', 'numba'))]
print(n, sorted(x for x in names if not x.startswith('arm_selforg.bag')))
''')
    assert out == '1 []'

"""DIR/REPORT.md: one section per experiment (kept in DIR/sections/), assembled in a fixed
order so that ``--only`` runs update their section and keep the others."""
from __future__ import annotations

import datetime
import glob
import os


def write_section(out: str, order: int, name: str, markdown: str) -> str:
    folder = os.path.join(out, 'sections')
    os.makedirs(folder, exist_ok=True)
    for old in glob.glob(os.path.join(folder, f'*_{name}.md')):
        os.remove(old)
    path = os.path.join(folder, f'{order:02d}_{name}.md')
    with open(path, 'w', encoding='utf-8') as fh:
        fh.write(markdown.rstrip() + '\n')
    return path


def table(header: list[str], rows: list[list]) -> str:
    """A markdown table."""
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    lines += ['| ' + ' | '.join(str(c) for c in row) + ' |' for row in rows]
    return '\n'.join(lines)


def assemble(out: str, header_lines: list[str]) -> str:
    """Write DIR/REPORT.md from the header and every section file present."""
    parts = ['# Reproduction report: Koglin, Sandor & Gros, self-organized robot arm', '',
             f'Generated {datetime.datetime.now().isoformat(timespec="seconds")} by '
             '`arm_selforg experiments`.', '']
    parts += header_lines
    for path in sorted(glob.glob(os.path.join(out, 'sections', '*.md'))):
        with open(path, encoding='utf-8') as fh:
            parts += ['', fh.read().rstrip()]
    path = os.path.join(out, 'REPORT.md')
    with open(path, 'w', encoding='utf-8') as fh:
        fh.write('\n'.join(parts) + '\n')
    return path

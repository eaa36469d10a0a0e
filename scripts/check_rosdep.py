#!/usr/bin/env python3
"""Does every dependency key of package.xml resolve with rosdep? (run by hand, not in CI)

    git clone https://github.com/ros/rosdistro /tmp/rosdistro
    python3 scripts/check_rosdep.py /tmp/rosdistro [--distro jazzy --distro kilted] [--os ubuntu]

A key resolves on a distribution when rosdep's ``rosdep/base.yaml`` or ``rosdep/python.yaml``
has a rule for the OS and each of its release platforms (``<distro>/distribution.yaml``;
Ubuntu noble for Jazzy and Kilted), or when the distribution releases a package of that name.
Prints one line per distribution and OS, and every key that does not resolve; exits 1 if any.
The manifest is parsed with catkin_pkg, the parser rosdep and colcon use.
"""
from __future__ import annotations

import argparse
import os
import sys

import yaml
from catkin_pkg.package import parse_package

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def rule_resolves(rule, platform: str) -> bool:
    """A rosdep rule for one OS: a package list, an installer mapping (pip, apt, ...), or
    rules per OS version (``platform``, else ``'*'``; ``null`` means not available)."""
    if isinstance(rule, list):
        return True
    if not isinstance(rule, dict):
        return False
    if any(k in rule for k in ('pip', 'apt', 'dnf', 'yum', 'packages', 'source')):
        return True
    sub = rule[platform] if platform in rule else rule.get('*')
    return sub is not None and rule_resolves(sub, platform)


def released_packages(distribution: dict) -> set[str]:
    out = set()
    for name, repo in distribution.get('repositories', {}).items():
        release = repo.get('release')
        if release:
            out.update(release.get('packages', [name]))
    return out


def dependency_keys(manifest: str) -> list[str]:
    pkg = parse_package(manifest)
    deps = (pkg.build_depends + pkg.buildtool_depends + pkg.exec_depends + pkg.test_depends +
            pkg.build_export_depends + pkg.doc_depends)
    return sorted({d.name for d in deps})


def unresolved(rosdistro: str, distro: str, os_name: str, keys: list[str]) -> dict[str, list]:
    """{platform: [keys that do not resolve there]} for one distribution and OS."""
    rules: dict = {}
    for name in ('base.yaml', 'python.yaml'):
        with open(os.path.join(rosdistro, 'rosdep', name), encoding='utf-8') as fh:
            rules.update(yaml.safe_load(fh))
    with open(os.path.join(rosdistro, distro, 'distribution.yaml'), encoding='utf-8') as fh:
        dist = yaml.safe_load(fh)
    released = released_packages(dist)
    out = {}
    for platform in dist.get('release_platforms', {}).get(os_name, []):
        out[platform] = [k for k in keys if k not in released and
                         not rule_resolves((rules.get(k) or {}).get(os_name), platform)]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('rosdistro', help='a checkout of https://github.com/ros/rosdistro')
    ap.add_argument('--distro', action='append', help='default: jazzy and kilted')
    ap.add_argument('--os', default='ubuntu', help='default: ubuntu')
    ap.add_argument('--manifest', default=os.path.join(HERE, 'package.xml'))
    args = ap.parse_args(argv)
    keys = dependency_keys(args.manifest)
    bad = 0
    for distro in args.distro or ['jazzy', 'kilted']:
        for platform, missing in unresolved(args.rosdistro, distro, args.os, keys).items():
            print(f'{distro} ({args.os} {platform}): {len(keys) - len(missing)} of {len(keys)} '
                  'keys resolve' + (f'; not: {", ".join(missing)}' if missing else ''))
            bad += len(missing)
    return 1 if bad else 0


if __name__ == '__main__':
    sys.exit(main())

"""One way from parameter files and overrides to a validated parameter set (no ROS).

Every command, node and experiment resolves its parameters here, with the same messages:

1. the variant is the last ``variant`` any layer sets (else ``config/model.yaml``'s);
2. the base is ``config/model.yaml`` (the values every variant shares, from the paper's section
   "Parameters" and "Moving objects") and the variant's preset (``config/<variant>.yaml``:
   Table 1's row and the variant's own parameters);
3. the layers (parameter files in order, then ``--set`` / ``-p`` overrides) are applied on top.
   A layer that names another variant than the final one was written for that variant: its
   values for the keys of that variant's preset are dropped (a note says which), so switching
   ``--variant`` loads the new variant's preset values and keeps the user's own changes;
4. unknown names are an error naming the closest known one; parameters of another variant are
   ignored with a note; every value is checked against its Spec (an integer is not a
   floating-point number, as in ROS 2); derived values are filled; cross-parameter rules run.

:func:`resolve` returns the :class:`~arm_selforg.core.params.Params`, the values of the
non-model parameters it was told about (node settings) and the notes (one line each).
"""
from __future__ import annotations

import copy
import re
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Mapping

import yaml

from . import arms, variants
from .params import COMMON, ParameterError, Params, Spec, complete, unknown_error
from .names import ARM_KINDS
from .paths import model_file

ROS_RESERVED = ('use_sim_time', 'start_type_description_service')
"""Parameters every ROS 2 node has; ``qos_overrides.*`` too."""


class YamlLoader(yaml.SafeLoader):
    """yaml.SafeLoader that also reads ``1e-3``, ``2e1`` as numbers (YAML 1.2 and ROS 2's
    parser do; PyYAML's YAML 1.1 would make them strings)."""


YamlLoader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$'),
    list('-+0123456789.'))


class DuplicateKey(yaml.YAMLError):
    """A mapping sets one key twice: refused with both line numbers, as ROS 2's parser
    refuses it (PyYAML would keep the last value)."""


def _construct_mapping(loader, node, deep=False):
    seen: dict = {}
    for key_node, _ in node.value:
        key, line = loader.construct_object(key_node, deep=True), key_node.start_mark.line + 1
        try:
            if key in seen:
                raise DuplicateKey(f'{key!r} is set twice (lines {seen[key]} and {line}): '
                                   'keep one')
            seen[key] = line
        except TypeError:       # an unhashable key: PyYAML's own error follows
            continue
    return yaml.SafeLoader.construct_mapping(loader, node, deep)


YamlLoader.add_constructor('tag:yaml.org,2002:map', _construct_mapping)


def load_yaml(stream):
    """Parse YAML text or a file object with :class:`YamlLoader`."""
    return yaml.load(stream, Loader=YamlLoader)


@dataclass(frozen=True)
class Layer:
    """Parameter values from one source (a file, ``--set``, a node's overrides)."""

    source: str
    values: Mapping[str, Any]


@dataclass
class Resolved:
    params: Params
    extra: dict = field(default_factory=dict)       # known non-model parameters (node settings)
    notes: list = field(default_factory=list)       # one line each
    differs: dict = field(default_factory=dict)     # name: its text in the DIFFERS note


DIFFERS = 'differs from the '
"""The start of the note that lists the given values that differ from the preset."""


def preset_file(variant: str) -> str:
    """The preset parameter file of a variant (built-in or an import path)."""
    path = variants.load(variant).preset_path()
    if path is None:
        raise ParameterError(f'variant {variant!r} has no preset file (<module>.yaml)')
    return path


def read_parameter_file(path: str) -> dict:
    """Merge every ``ros__parameters`` block of a ROS 2 parameter file ('/**' first). A text
    is parsed once in a process (``preset`` reads model.yaml and a preset for every
    parameter set: 6 ms of YAML each time); the file is read every time, and the caller gets
    its own copy."""
    try:
        with open(path, 'rb') as fh:
            data = fh.read()
    except FileNotFoundError:
        raise ParameterError(f'parameter file {path!r} does not exist') from None
    except OSError as exc:
        raise ParameterError(f'parameter file {path!r} cannot be read: '
                             f'{exc.strerror or exc}') from None
    return copy.deepcopy(_parsed(path, data))


@lru_cache(maxsize=64)
def _parsed(path: str, data: bytes) -> dict:
    """:func:`read_parameter_file`'s parse of the text ``data`` of ``path`` (errors are not
    kept)."""
    try:
        doc = load_yaml(data.decode('utf-8'))
    except UnicodeDecodeError:
        raise ParameterError(f'parameter file {path!r} is not UTF-8 text') from None
    except DuplicateKey as exc:
        raise ParameterError(f'parameter file {path!r}: {exc}') from None
    except yaml.YAMLError as exc:
        raise ParameterError(f'parameter file {path!r} is not valid YAML: '
                             f'{" ".join(str(exc).split())}') from None
    return parameter_values(doc, f'parameter file {path!r}')


def parameter_values(doc, source: str) -> dict:
    """The merged ``ros__parameters`` blocks of a parsed ROS 2 parameter file ('/**' first);
    ``source`` names it in errors."""
    if not isinstance(doc, dict):
        raise ParameterError(f'{source}: expected a mapping of node names to '
                             '{ros__parameters: {...}}')
    blocks = []
    for node, body in doc.items():
        if not isinstance(body, dict) or not isinstance(body.get('ros__parameters'), dict):
            raise ParameterError(f'{source}: node entry {node!r} has no '
                                 "'ros__parameters' mapping")
        blocks.append((0 if node == '/**' else 1, body['ros__parameters']))
    merged: dict = {}
    for _, block in sorted(blocks, key=lambda b: b[0]):
        merged.update(block)
    return merged


def file_layer(path: str) -> Layer:
    return Layer(path, read_parameter_file(path))


def set_layer(items, source: str = '--set') -> Layer:
    """``['U_m=20.0', 'variant=TP']`` as a layer; each VALUE is a YAML value."""
    out = {}
    for item in items:
        name, sep, text = item.partition('=')
        name = name.strip()
        if not sep or not name:
            raise ParameterError(f'{source} {item!r}: expected NAME=VALUE')
        try:
            out[name] = load_yaml(text)
        except yaml.YAMLError as exc:
            raise ParameterError(f'{source} {item!r}: the value is not valid YAML '
                                 f'({" ".join(str(exc).split()[:8])})') from None
    return Layer(source, out)


def _known_model(variant, arm) -> dict[str, Spec]:
    return {**COMMON, **arm.PARAMETERS, **variant.parameters}


def _other_arms(arm) -> dict[str, Spec]:
    """The parameters of the arm kinds other than ``arm``."""
    out: dict[str, Spec] = {}
    for name in ARM_KINDS:
        if name != arm.NAME:
            out.update(arms.module(name).PARAMETERS)
    return out


def _reserved(name: str) -> bool:
    return name in ROS_RESERVED or name.startswith('qos_overrides.')


def resolve(layers: list[Layer], extra: Mapping[str, Spec] | None = None,
            strict: bool = True) -> Resolved:
    """Resolve ``layers`` over model.yaml and the variant's preset (see the module doc).

    ``extra``: non-model parameters that are known (node settings): their values are checked
    and returned in ``Resolved.extra``. ``strict``: an unknown name is an error (else a note).
    """
    extra = dict(extra or {})
    base = read_parameter_file(model_file())
    name = base.get('variant')
    for layer in layers:
        if 'variant' in layer.values:
            name = layer.values['variant']
    variant = variants.load(name)
    arm_name = base.get('arm')
    for layer in layers:
        if 'arm' in layer.values:
            arm_name = layer.values['arm']
    arm = arms.module(arm_name)
    preset_path = variant.preset_path()
    preset = read_parameter_file(preset_path) if preset_path else {}
    values: dict[str, Any] = {**base, **preset}
    reference = dict(values)
    given: set[str] = set()
    notes: list[str] = []
    presets_of: dict[str, set] = {}
    for layer in layers:
        vals = dict(layer.values)
        other = vals.get('variant')
        if other is not None and variants.load(other).module is not variant.module:
            if other not in presets_of:
                path = variants.load(other).preset_path()
                presets_of[other] = set(read_parameter_file(path)) - {'variant'} if path \
                    else set()
            dropped = sorted(k for k in vals if k in presets_of[other])
            for k in dropped:
                del vals[k]
            if dropped:
                notes.append(f'{layer.source} is written for variant {other}; for {name} its '
                             f'{", ".join(dropped)} come from the {name} preset')
        values.update(vals)
        given.update(vals)
    known = _known_model(variant, arm)
    others = variants.all_parameters()
    other_arms = {k: s for k, s in _other_arms(arm).items() if k not in known}
    model_values, extra_values, ignored, ignored_arm = {}, {}, [], []
    for key, value in values.items():
        if key in known:
            model_values[key] = value
        elif key in extra:
            extra_values[key] = extra[key].check(value) if value is not None else None
        elif _reserved(key):
            continue
        elif key in others:
            ignored.append(key)
        elif key in other_arms:
            if key in given:
                ignored_arm.append(key)
        elif strict:
            raise unknown_error(key, list(known) + list(extra) + list(others))
        else:
            notes.append(f'unknown parameter {key!r} ignored')
    if ignored:
        notes.append(f'variant {name} has no {", ".join(sorted(ignored))}: ignored')
    if ignored_arm:
        notes.append(f'arm {arm.NAME} has no {", ".join(sorted(ignored_arm))}: ignored')
    for key, spec in known.items():
        if model_values.get(key) is None and not (spec.derived or spec.kind == 'floats'):
            if key in model_values:
                raise ParameterError(f'parameter {key!r} is null (unset) in the given files: '
                                     f'allowed {spec.range_text()}')
            raise ParameterError(f'parameter {key!r} has no value: neither {model_file()} '
                                 f'nor the {name} preset nor the given files set it')
    params = complete(model_values, variant,
                      frozenset(k for k in given if values.get(k) is not None), arm)
    checked = params.public()
    changed = {k: f'{k} = {checked[k]!r} ({name} preset {reference[k]!r})' for k in known
               if k in reference and k in given and checked[k] != reference[k]
               and k != 'variant'}
    if changed:
        notes.append(f'{DIFFERS}{name} preset: ' + ', '.join(changed.values()))
    return Resolved(params, extra_values, notes, changed)


def resolve_values(values: Mapping[str, Any]) -> Params:
    """A parameter set from one complete or partial mapping (over the presets)."""
    return resolve([Layer('values', values)], strict=True).params


def preset(variant: str = 'ED', **changes) -> Params:
    """The preset parameters of ``variant`` with ``changes`` (keyword overrides)."""
    return resolve([Layer('preset', {'variant': variant}), Layer('changes', changes)]).params


def with_variant(params: Params, variant: str) -> Params:
    """Switch ``params`` to ``variant`` with its preset. Every key the old variant's preset
    sets (kappa_v, s_v and the old variant's own parameters) is dropped, changed or not, so
    those of the new variant come from its preset (``preset('ED', kappa_v=3.0)`` switched to
    TP has TP's kappa_v 4.3); changes to the other parameters (config/model.yaml's, e.g. U_m)
    are kept."""
    mine = {k: v for k, v in params.items() if k in params.given or k == 'variant'}
    return resolve([Layer('parameters', mine), Layer('switch', {'variant': variant})]).params


def as_parameter_file(values: Mapping[str, Any], header: str = '') -> str:
    """A ``/**: ros__parameters:`` YAML text of ``values`` (floats stay floats)."""
    body = yaml.safe_dump({'/**': {'ros__parameters': {k: v for k, v in values.items()
                                                       if v is not None and v != []}}},
                          sort_keys=False, default_flow_style=False)
    return (header + '\n' if header else '') + body


def command_line(configs=(), variant: str | None = None, sets=(), flags: Mapping | None = None,
                 extra: Mapping[str, Spec] | None = None) -> Resolved:
    """What the commands resolve: parameter files in order, then ``--variant``, then the
    ``--set NAME=VALUE`` items, then named flags (e.g. ``--seed``) that were given."""
    layers = [file_layer(path) for path in configs]
    if variant is not None:
        layers.append(Layer('--variant', {'variant': variant}))
    if sets:
        layers.append(set_layer(sets))
    given = {k: v for k, v in (flags or {}).items() if v is not None}
    if given:
        layers.append(Layer('options', given))
    return resolve(layers, extra=extra)

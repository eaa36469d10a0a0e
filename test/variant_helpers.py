"""Test variants written to a file at run time (a variant module outside the package)."""

OVERFLOW_VARIANT = '''
"""OV: a test variant whose state g grows as g' = rate g: at rate 1000 1/s it overflows
within 300 steps of dt = 0.01 s; at rate 0 it stays 1."""
from arm_selforg.core.jit import equation
from arm_selforg.core.params import Spec

NAME = 'OV'
STATE = (('g', '1', 'a growing number'),)
PARAMETERS = (Spec('rate', '1/s', 'growth rate', 'test', lo=0.0, hi=1e3),)


def initial_state(params):
    return (1.0,)


@equation
def dissipation(s, U, p):
    return -1.0 + 0.0 * s[0]


@equation
def rates(s, U, p):
    return (p.rate * s[0],)
'''

"""What the paper reports, for comparison in the report (results; its parameters are only in
``config/*.yaml``)."""

PAPER_RESULTS = {
    'ED': {'p_close': 0.44, 'p_new': 0.17},
    'TP': {'p_close': 0.69, 'p_new': 0.07},
    'AT': {'p_close': 0.44, 'p_new': 0.14},
}
"""Section "Robustness with respect to parameter changes": P_close and P_new, n = 3, M-PV."""

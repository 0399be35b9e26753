"""Experiments built on the benchmark: ``intrinsic`` is the error model's study
(``crazyland intrinsic``, docs/intrinsic.md).
"""

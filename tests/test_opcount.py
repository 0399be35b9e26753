"""Operation counts are measured by running the code (leaderboard.studies.opcount)."""

from __future__ import annotations

import math
import sys

import numpy as np

from leaderboard.studies import intrinsic
from leaderboard.studies.opcount import OpCount, counted, counting_math


def test_counts_a_matrix_vector_product_and_functions():
    """Fails if a 3x3 matrix times a 3-vector is not counted as 9 multiplications and 6 additions,
    or if sqrt/sin/cos through the counting math module are not counted.
    """
    count = OpCount()
    r = counted(np.arange(9.0).reshape(3, 3), count) @ counted([1.0, 2.0, 3.0], count)
    assert [float(x) for x in r] == [8.0, 26.0, 44.0]
    assert count.by_op == {"*": 9, "+": 6} and count.arithmetic == 15
    with counting_math(count, sys.modules[__name__]):
        y = math.sqrt(4.0) + math.sin(0.0) * math.cos(0.0)
    assert float(y) == 2.0 and count.sqrt == 1 and count.sin_cos == 2 and count.arithmetic == 17


def test_live_correction_is_o1_and_the_literal_update_o_n():
    """Fails if the collapsed live correction's counted operations depend on N, or if the
    literal Eq. 2 update does not grow by the same amount for every extra basis point.
    """
    for kind in ("spherical", "rich"):
        assert intrinsic.flops_per_step(kind, 10) == intrinsic.flops_per_step(kind, 1000)
    a, b, c = (intrinsic.flops_per_step("naive_N", n)["arithmetic"] for n in (10, 20, 30))
    assert b - a == c - b > 0
    assert (
        intrinsic.flops_per_step("naive_N", 500)["arithmetic"]
        > 100 * (intrinsic.flops_per_step("spherical", 500)["arithmetic"])
    )

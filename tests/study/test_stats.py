import pytest
from scipy import stats as scipy_stats

from lilac.study.stats import holm, mcnemar, wilcoxon, wilson


def test_wilson_interval_known_values_and_edges():
    low, high = wilson(0, 10)
    assert low == 0.0 and high == pytest.approx(0.2775, abs=1e-4)
    low, high = wilson(10, 10)
    assert high == pytest.approx(1.0) and low == pytest.approx(0.7225, abs=1e-4)
    low, high = wilson(7, 20)
    assert low == pytest.approx(0.1812, abs=1e-4) and high == pytest.approx(0.5671, abs=1e-4)
    assert wilson(0, 0) == (0.0, 1.0)


def test_mcnemar_uses_only_discordant_pairs():
    a = [True] * 5 + [False] * 10 + [True, False]
    b = [True] * 5 + [True] * 10 + [False, False]
    result = mcnemar(a, b)
    assert (result["a_only"], result["b_only"]) == (1, 10)
    assert result["p"] == pytest.approx(scipy_stats.binomtest(10, 11, 0.5).pvalue)
    assert mcnemar([True, False], [True, False])["p"] == 1.0
    with pytest.raises(ValueError, match="same number"):
        mcnemar([True], [True, False])


def test_wilcoxon_and_holm():
    assert wilcoxon([1.0, 2.0], [1.0, 2.0])["p"] == 1.0
    faster = wilcoxon([60.0] * 12, [10.0 + i for i in range(12)])
    assert faster["p"] < 0.01 and faster["median_difference"] < 0
    adjusted = holm([0.01, 0.04, 0.03])
    assert adjusted == pytest.approx([0.03, 0.06, 0.06])
    assert all(a >= p for a, p in zip(adjusted, [0.01, 0.04, 0.03], strict=True))

"""Honest numbers for small evaluations: success counts with 95% Wilson score intervals, and means over a few
training seeds with Student-t intervals."""

from __future__ import annotations

import math

Z95 = 1.959963984540054


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """95% Wilson score interval for a binomial proportion (well behaved at 0/n and n/n, unlike Wald)."""
    if n <= 0:
        return (float("nan"), float("nan"))
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    # At 0/n and n/n the bound is exactly 0 or 1; computed, it can land a rounding error inside.
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return (low, high)


def format_rate(successes: int, n: int) -> str:
    """'0.80 [0.49, 0.94] (8/10)'"""
    if n <= 0:
        return "n/a"
    low, high = wilson_interval(successes, n)
    return f"{successes / n:.2f} [{low:.2f}, {high:.2f}] ({successes}/{n})"


def mean_and_sd(values: list[float]) -> tuple[float, float]:
    """Mean and sample standard deviation (n - 1); the deviation is nan for fewer than two values."""
    n = len(values)
    if n == 0:
        return (float("nan"), float("nan"))
    mean = sum(values) / n
    if n < 2:
        return (mean, float("nan"))
    return (mean, math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1)))


def t_interval(values: list[float], confidence: float = 0.95) -> tuple[float, float]:
    """Student-t interval for the mean of `values` (e.g. one number per training seed): mean +- t * sd / sqrt(n),
    t the (1 + confidence) / 2 quantile with n - 1 degrees of freedom; nan for fewer than two values. With the
    handful of seeds a grid trains it is wide (3 seeds: t = 4.30), which is what 3 seeds can tell."""
    n = len(values)
    mean, sd = mean_and_sd(values)
    if n < 2:
        return (float("nan"), float("nan"))
    from scipy.stats import t

    half = float(t.ppf((1 + confidence) / 2, n - 1)) * sd / math.sqrt(n)
    return (mean - half, mean + half)

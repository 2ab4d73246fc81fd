"""Quadratic response surfaces with ANOVA and lack of fit, as Design-Expert reports them.

The model is fitted in coded units, x = (X − centre) / half-range, where the centre and
half-range come from the minimum and maximum of each factor column (the design ranges).
Term sums of squares are Type II (statsmodels ``anova_lm(typ=2)``); for the face-centred designs
of :mod:`soilbin.calibration.doe` they equal Design-Expert's partial sums of squares. The
residual is split into pure error (scatter of replicated design points about their own mean)
and lack of fit (the rest). Terms are named from the factor names: ``A``, ``A:B``, ``A^2``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import statsmodels.formula.api as smf
from scipy import optimize, stats
from statsmodels.stats.anova import anova_lm

from soilbin.errors import InputError

#: A model term as sorted factor indices: ``(i,)`` linear, ``(i, j)`` interaction, ``(i, i)``
#: quadratic; ``()`` is the intercept.
Term = tuple[int, ...]

ANOVA_COLUMNS = ["sum_sq", "df", "mean_sq", "F", "p"]
TIE_BREAK_RULE = (
    "among all settings inside the design box whose prediction equals the target, the one "
    "closest to the design centre (smallest Euclidean norm in coded units)"
)


def full_quadratic_terms(n_factors: int) -> list[Term]:
    """Terms of the full quadratic model in Design-Expert order: linear, interactions, squares.

    Examples
    --------
    >>> full_quadratic_terms(2)
    [(0,), (1,), (0, 1), (0, 0), (1, 1)]
    """
    linear = [(i,) for i in range(n_factors)]
    interactions = list(itertools.combinations(range(n_factors), 2))
    squares = [(i, i) for i in range(n_factors)]
    return linear + interactions + squares


def term_name(term: Term, factor_names: Sequence[str]) -> str:
    """Name of a term from the factor names: ``A``, ``A:B``, ``A^2`` or ``Intercept``.

    Examples
    --------
    >>> term_name((0, 0), ["yield_strength_Pa", "restitution"])
    'yield_strength_Pa^2'
    """
    if not term:
        return "Intercept"
    if len(term) == 2 and term[0] == term[1]:
        return f"{factor_names[term[0]]}^2"
    return ":".join(factor_names[i] for i in term)


def _parents(term: Term) -> set[Term]:
    """Lower-order terms a hierarchical model must keep while *term* stays."""
    return {(i,) for i in term} if len(term) > 1 else set()


def _formula_term(term: Term) -> str:
    if len(term) == 2 and term[0] == term[1]:
        return f"I(x{term[0]} ** 2)"
    return ":".join(f"x{i}" for i in term)


def _model_matrix(coded: np.ndarray, terms: Sequence[Term]) -> np.ndarray:
    columns = [np.ones(coded.shape[0])]
    columns += [np.prod(coded[:, list(t)], axis=1) for t in terms]
    return np.column_stack(columns)


def _to_actual(
    coefficients: np.ndarray, terms: Sequence[Term], centre: np.ndarray, half: np.ndarray
) -> dict[Term, float]:
    """Expand the coded polynomial, x_i = X_i / h_i − c_i / h_i, into actual-unit monomials."""
    scale, shift = 1.0 / half, -centre / half
    actual: dict[Term, float] = {(): float(coefficients[0])}
    for beta, term in zip(coefficients[1:], terms, strict=True):
        for picks in itertools.product((True, False), repeat=len(term)):
            monomial = tuple(sorted(i for i, keep in zip(term, picks, strict=True) if keep))
            factor = math.prod(
                scale[i] if keep else shift[i] for i, keep in zip(term, picks, strict=True)
            )
            actual[monomial] = actual.get(monomial, 0.0) + float(beta * factor)
    return actual


def _clean(value: float) -> float | None:
    return None if value is None or not np.isfinite(value) else float(value)


@dataclass
class ResponseSurface:
    """A fitted quadratic response surface with its ANOVA and fit statistics.

    Attributes
    ----------
    response : str
        Response column name.
    factors : tuple of str
        Factor column names, in the order given.
    low, high : numpy.ndarray
        Factor minima and maxima of the data (coded −1 and +1).
    terms : list of Term
        Model terms kept (see :data:`Term`); ``term_names`` gives their names.
    removed_terms : list of str
        Terms dropped by the hierarchical backward reduction, in the order dropped.
    reduce_alpha : float or None
        Significance level used to drop terms (None: full quadratic).
    anova : pandas.DataFrame
        Rows ``model``, each term, ``residual``, ``lack_of_fit``, ``pure_error``, ``total``;
        columns ``sum_sq``, ``df``, ``mean_sq``, ``F``, ``p`` (NaN where not defined).
    coefficients_coded, coefficients_actual : dict of str to float
        Polynomial coefficients in coded and in actual units, ``Intercept`` first.
    r2, adj_r2, pred_r2 : float
        R², adjusted R² and predicted R² = 1 − PRESS / SS_total.
    adeq_precision : float
        Range of the predictions over the design points divided by sqrt(p · MSE / n).
    cv_percent, std_dev, mean, press : float
        100 · sqrt(MSE) / mean, sqrt(MSE), mean response, PRESS.
    n_runs : int
        Number of runs fitted.
    """

    response: str
    factors: tuple[str, ...]
    low: np.ndarray
    high: np.ndarray
    terms: list[Term]
    removed_terms: list[str]
    reduce_alpha: float | None
    anova: pd.DataFrame
    coefficients_coded: dict[str, float]
    coefficients_actual: dict[str, float]
    r2: float
    adj_r2: float
    pred_r2: float
    adeq_precision: float
    cv_percent: float
    std_dev: float
    mean: float
    press: float
    n_runs: int
    _beta: np.ndarray = field(repr=False)

    @property
    def term_names(self) -> list[str]:
        """Names of the kept terms."""
        return [term_name(t, self.factors) for t in self.terms]

    def encode(self, actual: np.ndarray) -> np.ndarray:
        """Actual factor values (n × k) to coded units."""
        centre, half = (self.high + self.low) / 2.0, (self.high - self.low) / 2.0
        return (np.asarray(actual, dtype=float) - centre) / half

    def decode(self, coded: np.ndarray) -> np.ndarray:
        """Coded factor values (n × k) to actual units."""
        centre, half = (self.high + self.low) / 2.0, (self.high - self.low) / 2.0
        return np.asarray(coded, dtype=float) * half + centre

    def predict_coded(self, coded: np.ndarray) -> np.ndarray:
        """Predicted response at coded factor values (n × k)."""
        coded = np.atleast_2d(np.asarray(coded, dtype=float))
        return _model_matrix(coded, self.terms) @ self._beta

    def predict(self, settings: pd.DataFrame | Mapping[str, float | Sequence[float]]):
        """Predicted response at factor settings in actual units.

        Parameters
        ----------
        settings : pandas.DataFrame or mapping
            A column (or key) per factor name, in actual units.

        Returns
        -------
        float or numpy.ndarray
            A float when every value of a mapping is a scalar, otherwise one value a row.
        """
        missing = [f for f in self.factors if f not in settings]
        if missing:
            raise InputError("settings", missing, f"values for every factor {list(self.factors)}")
        scalar = isinstance(settings, Mapping) and all(
            np.ndim(settings[f]) == 0 for f in self.factors
        )
        actual = np.column_stack([np.atleast_1d(np.asarray(settings[f])) for f in self.factors])
        predicted = self.predict_coded(self.encode(actual))
        return float(predicted[0]) if scalar else predicted

    def to_dict(self) -> dict:
        """Plain-JSON form: the ANOVA rows, both coefficient maps and the fit statistics."""
        rows = []
        for name, row in self.anova.iterrows():
            entry = {"term": name}
            entry.update({c: _clean(row[c]) for c in ANOVA_COLUMNS})
            entry["df"] = None if entry["df"] is None else int(entry["df"])
            rows.append(entry)
        return {
            "response": self.response,
            "factors": list(self.factors),
            "coding": {
                f: {"low": float(lo), "high": float(hi)}
                for f, lo, hi in zip(self.factors, self.low, self.high, strict=True)
            },
            "terms": self.term_names,
            "removed_terms": list(self.removed_terms),
            "reduce_alpha": self.reduce_alpha,
            "anova": rows,
            "coefficients_coded": dict(self.coefficients_coded),
            "coefficients_actual": dict(self.coefficients_actual),
            "r2": _clean(self.r2),
            "adj_r2": _clean(self.adj_r2),
            "pred_r2": _clean(self.pred_r2),
            "adeq_precision": _clean(self.adeq_precision),
            "cv_percent": _clean(self.cv_percent),
            "std_dev": _clean(self.std_dev),
            "mean": _clean(self.mean),
            "press": _clean(self.press),
            "n_runs": self.n_runs,
        }


def _check_data(data: pd.DataFrame, response: str, factors: Sequence[str]) -> pd.DataFrame:
    columns = list(map(str, data.columns))
    if len(factors) < 1 or len(set(factors)) != len(factors):
        raise InputError("factors", list(factors), "one or more distinct column names")
    for field_name, name in [("response", response)] + [("factors", f) for f in factors]:
        if name not in data.columns:
            raise InputError(field_name, name, f"a column of the data: one of {columns}")
    if response in factors:
        raise InputError("response", response, "a column that is not also a factor")
    table = data[[*factors, response]].apply(pd.to_numeric, errors="coerce")
    bad = [c for c in table.columns if table[c].isna().any()]
    if bad:
        raise InputError("columns", bad, "numeric with no missing values")
    flat = [f for f in factors if table[f].max() <= table[f].min()]
    if flat:
        raise InputError("factors", flat, "columns that vary (min < max) across the runs")
    return table


def _fit_terms(table: pd.DataFrame, coded: np.ndarray, terms: Sequence[Term]):
    frame = pd.DataFrame(coded, columns=[f"x{i}" for i in range(coded.shape[1])])
    frame["y"] = table.iloc[:, -1].to_numpy(float)
    formula = "y ~ " + " + ".join(_formula_term(t) for t in terms)
    results = smf.ols(formula, data=frame).fit()
    typ2 = anova_lm(results, typ=2)
    return results, typ2


def fit_response_surface(
    data: pd.DataFrame,
    response: str,
    factors: Sequence[str],
    reduce_alpha: float | None = None,
) -> ResponseSurface:
    """Fit a quadratic response surface in coded units with ANOVA and lack of fit.

    Parameters
    ----------
    data : pandas.DataFrame
        One row per run with the factor columns (actual units) and the response column.
    response : str
        Response column, e.g. ``bulk_density_kg_m3``.
    factors : sequence of str
        Factor columns; their min and max define the coding (−1 … +1) and name the terms.
    reduce_alpha : float, optional
        Drop terms one at a time, largest p first, while p > *reduce_alpha*, keeping the model
        hierarchical: a main effect stays while an interaction or square containing it stays.

    Returns
    -------
    ResponseSurface

    Examples
    --------
    >>> from soilbin.calibration.doe import face_centred_ccd
    >>> design = face_centred_ccd({"a": (0.0, 2.0), "b": (10.0, 20.0)}, center_points=3)
    >>> design["y"] = 5 + 2 * design["a"] + 0.1 * design["b"] ** 2 + [0, 0, 0, 0, 0, 0, 0, 0,
    ...                                                               -0.1, 0.0, 0.1]
    >>> surface = fit_response_surface(design, "y", ["a", "b"])
    >>> round(surface.coefficients_actual["b^2"], 9)
    0.1
    """
    factors = [str(f) for f in factors]
    if reduce_alpha is not None and not 0.0 < reduce_alpha < 1.0:
        raise InputError("reduce_alpha", reduce_alpha, "a significance level in (0, 1)")
    table = _check_data(data, response, factors)
    k = len(factors)
    terms = full_quadratic_terms(k)
    n = len(table)
    if n < len(terms) + 2:
        raise InputError(
            "runs",
            n,
            f"at least {len(terms) + 2} for a full quadratic in {k} factors "
            f"({len(terms) + 1} coefficients and one residual degree of freedom)",
        )
    actual = table[factors].to_numpy(float)
    low, high = actual.min(axis=0), actual.max(axis=0)
    coded = (actual - (high + low) / 2.0) / ((high - low) / 2.0)
    if np.linalg.matrix_rank(_model_matrix(coded, terms)) < len(terms) + 1:
        raise InputError("design", f"{n} runs", "a design that supports a full quadratic model")

    removed: list[str] = []
    results, typ2 = _fit_terms(table, coded, terms)
    while reduce_alpha is not None:
        needed = set().union(*(_parents(t) for t in terms))
        candidates = [t for t in terms if t not in needed]
        p_values = {t: typ2.loc[_formula_term(t), "PR(>F)"] for t in candidates}
        worst = max(p_values, key=p_values.get, default=None)
        if worst is None or not p_values[worst] > reduce_alpha or len(terms) == 1:
            break
        terms = [t for t in terms if t != worst]
        removed.append(term_name(worst, factors))
        results, typ2 = _fit_terms(table, coded, terms)

    names = [term_name(t, factors) for t in terms]
    y = table[response].to_numpy(float)
    mse = float(results.mse_resid)
    ss_total = float(results.centered_tss)

    groups = pd.Series(y).groupby([np.round(coded[:, i], 9) for i in range(k)])
    ss_pure = float(((y - groups.transform("mean").to_numpy()) ** 2).sum())
    df_pure = int(n - groups.ngroups)
    ss_resid, df_resid = float(results.ssr), round(results.df_resid)
    ss_lof, df_lof = ss_resid - ss_pure, df_resid - df_pure
    ms_pure = ss_pure / df_pure if df_pure > 0 else np.nan
    ms_lof = ss_lof / df_lof if df_lof > 0 else np.nan
    f_lof = ms_lof / ms_pure if df_pure > 0 and df_lof > 0 and ms_pure > 0 else np.nan
    p_lof = float(stats.f.sf(f_lof, df_lof, df_pure)) if np.isfinite(f_lof) else np.nan

    rows = {
        "model": [
            results.ess,
            results.df_model,
            results.ess / results.df_model,
            results.fvalue,
            results.f_pvalue,
        ],
    }
    for term, name in zip(terms, names, strict=True):
        ss, df_t, f_t, p_t = typ2.loc[_formula_term(term), ["sum_sq", "df", "F", "PR(>F)"]]
        rows[name] = [ss, df_t, ss / df_t, f_t, p_t]
    rows["residual"] = [ss_resid, df_resid, mse, np.nan, np.nan]
    rows["lack_of_fit"] = [ss_lof, df_lof, ms_lof, f_lof, p_lof]
    rows["pure_error"] = [ss_pure, df_pure, ms_pure, np.nan, np.nan]
    rows["total"] = [ss_total, n - 1, np.nan, np.nan, np.nan]
    anova = pd.DataFrame.from_dict(rows, orient="index", columns=ANOVA_COLUMNS).astype(float)
    anova.index.name = "term"

    leverage = results.get_influence().hat_matrix_diag
    press = float(results.get_influence().ess_press) if leverage.max() < 1.0 - 1e-10 else np.nan
    beta = results.params.to_numpy(float)
    n_params = len(beta)
    fitted = results.fittedvalues.to_numpy(float)
    adeq = (fitted.max() - fitted.min()) / math.sqrt(n_params * mse / n) if mse > 0 else np.inf
    actual_coefs = _to_actual(beta, terms, (high + low) / 2.0, (high - low) / 2.0)
    return ResponseSurface(
        response=response,
        factors=tuple(factors),
        low=low,
        high=high,
        terms=list(terms),
        removed_terms=removed,
        reduce_alpha=reduce_alpha,
        anova=anova,
        coefficients_coded=dict(zip(["Intercept", *names], map(float, beta), strict=True)),
        coefficients_actual={term_name(t, factors): actual_coefs.get(t, 0.0) for t in [(), *terms]},
        r2=float(results.rsquared),
        adj_r2=float(results.rsquared_adj),
        pred_r2=1.0 - press / ss_total,
        adeq_precision=float(adeq),
        cv_percent=100.0 * math.sqrt(mse) / float(y.mean()) if y.mean() != 0 else np.nan,
        std_dev=math.sqrt(mse),
        mean=float(y.mean()),
        press=press,
        n_runs=n,
        _beta=beta,
    )


def optimize_to_target(surface: ResponseSurface, target: float) -> dict:
    """Find factor settings inside the design space whose prediction equals *target*.

    Many settings usually hit the target (a level surface of the model); the one returned is
    the setting closest to the design centre in coded units (:data:`TIE_BREAK_RULE`), found
    with SLSQP (equality constraint, box bounds −1 … +1) from several starts. When the target
    lies outside the range of the model over the design box, the box point whose prediction is
    nearest the target is returned with ``target_met`` False.

    Parameters
    ----------
    surface : ResponseSurface
        The fitted model.
    target : float
        Desired response, in the response's units.

    Returns
    -------
    dict
        ``factors`` (actual units), ``coded``, ``predicted``, ``target``, ``target_met``,
        ``distance_from_centre_coded`` and ``rule``.

    Examples
    --------
    >>> from soilbin.calibration.doe import face_centred_ccd
    >>> design = face_centred_ccd({"a": (0.0, 2.0), "b": (0.0, 2.0)}, center_points=3)
    >>> design["y"] = design["a"] + design["b"] + ([0] * 8 + [-0.1, 0.0, 0.1])
    >>> best = optimize_to_target(fit_response_surface(design, "y", ["a", "b"]), 3.0)
    >>> round(best["factors"]["a"], 4), round(best["factors"]["b"], 4)
    (1.5, 1.5)
    """
    target = float(target)
    if not np.isfinite(target):
        raise InputError("target", target, "a finite number")
    k = len(surface.factors)
    bounds = [(-1.0, 1.0)] * k

    def predicted(z: np.ndarray) -> float:
        return float(surface.predict_coded(z)[0])

    starts = [np.zeros(k)] + [
        np.array(p, dtype=float) for p in itertools.product((-1, 1), repeat=k)
    ]
    extremes = []
    for sign in (1.0, -1.0):
        runs = [
            optimize.minimize(
                lambda z, s=sign: s * predicted(z), z0, method="L-BFGS-B", bounds=bounds
            )
            for z0 in starts
        ]
        extremes.append(min(runs, key=lambda r: r.fun).x)
    z_low, z_high = extremes
    y_low, y_high = predicted(z_low), predicted(z_high)
    tol = 1e-9 * max(1.0, abs(target), y_high - y_low)

    if target <= y_low - tol or target >= y_high + tol:
        best = z_low if target < y_low else z_high
    else:
        span = z_high - z_low
        t_root = (
            optimize.brentq(lambda t: predicted(z_low + t * span) - target, 0.0, 1.0, xtol=1e-14)
            if y_high - y_low > tol
            else 0.0
        )
        candidates = [z_low + t_root * span]
        constraint = {"type": "eq", "fun": lambda z: predicted(z) - target}
        for z0 in [np.zeros(k), candidates[0], z_low, z_high, *starts[1:]]:
            run = optimize.minimize(
                lambda z: float(z @ z),
                z0,
                method="SLSQP",
                bounds=bounds,
                constraints=[constraint],
                options={"ftol": 1e-12, "maxiter": 200},
            )
            z = np.clip(run.x, -1.0, 1.0)
            if abs(predicted(z) - target) <= 1e3 * tol:
                candidates.append(z)
        best = min(candidates, key=lambda z: float(z @ z))

    value = predicted(best)
    actual = surface.decode(best[None, :])[0]
    return {
        "target": target,
        "predicted": value,
        "target_met": bool(abs(value - target) <= 1e3 * tol),
        "factors": dict(zip(surface.factors, map(float, actual), strict=True)),
        "coded": dict(zip(surface.factors, map(float, best), strict=True)),
        "distance_from_centre_coded": float(np.linalg.norm(best)),
        "rule": TIE_BREAK_RULE,
    }

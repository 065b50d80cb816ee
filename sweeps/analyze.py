#!/usr/bin/python3
"""
analyze.py: statistics and figures of one sweep's results.

    analyze.py RESULTS.csv -o DIR [--tolerance PP] [--only-unit UNIT]

`sweep analyze` runs this file with Debian's /usr/bin/python3 (numpy,
pandas, scipy, statsmodels and matplotlib come from Debian packages and
load only there).  RESULTS.csv is the long-form file `sweep` appends to:
one row per (design point, config, unit, level) with the factor columns
of the design (scene, depth, res, tile, units, assign, traversal,
precision, camera, preset, lines, ways, policy, line_nodes, index), the
bookkeeping keys (point, trace_key) and cachesim's columns (config, unit,
level, accesses, hits, misses, compulsory, capacity, conflict, hit_rate,
osm_reads, naive_reads, cache_bytes, osm_bytes, how, hit_rate_err).
Levels are octree depths 0..D-1 of the internal nodes (D = `depth`, the
voxel level), so the thesis's "leaf level" is level D-1 here.

What it writes into DIR (created when missing), each file atomically (a
temporary file in DIR, then os.replace), so a failed run leaves no partial
file and never a summary.md of its own:

  summary.md   the design found (factors, levels, points), the factorial
               ANOVA of the total hit rate and of log10(OsM reads) with
               effect sizes and a residual normality test, Kruskal-Wallis
               per factor with epsilon squared, the recommended cache size
               per depth next to the thesis's, the mean hit rate per level
               per depth and the check of the thesis's per-level finding,
               the list of figures and the notes (what was skipped, why).
  *.png *.svg  the figures of section 6 below, the equivalents of the
               thesis's figures 7.4-7.14 plus the ANOVA residual plots.

Layout of this file, in the order a run goes:

  0. import_libs(): the heavy imports, done only after the command line
     and the file's header passed (so those errors are quick);
  1. tuning knobs (each with its default and its effect);
  2. small helpers: the one-line error and exit, natural sort of level
     labels, atomic writers of text and figures, Markdown tables;
  3. check_header() (csv module: the file exists, is not empty, has the
     required columns), then load(): read the CSV with pandas, convert
     and check the numeric columns;
  4. design(): which factors vary, which are aliased with another;
  5. anova() and kruskal(): the statistics of one response;
  6. the figures, one function each, that raise Skip when the data
     cannot support them (a factor with one level, no usable rows);
  7. recommended_sizes() and per_level(): the two derived tables;
  8. main(): parse the command line, run 3-7, write summary.md last.

Aggregation rules used throughout (also stated in summary.md): rows are
selected with unit == --only-unit (default `all`, the sum over units);
"total" means level == total; hit rates averaged over the factors a
figure does not show are plain means of the rows' hit rates (every design
point weighs the same), OsM reads are averaged geometrically (they span
decades).  The `naive` preset (no cache) is left out of the hit-rate
figures and tables other than the ANOVA, where it is a level like any
other; bypassed levels (how == bypass) and levels that read nothing
(accesses == 0) are left out of the per-level figures and tables.

Exit status: 0 on success; 1 on a bad input file (missing, empty, not a
CSV, a required column missing, a non-numeric value) or an output that
cannot be written, with one line on stderr naming the file and the
problem; 2 on a bad command line (argparse).
"""

import argparse
import csv
import itertools
import gzip
import math
import os
import re
import sys
import tempfile
import warnings

PROG = "analyze.py"


def fail(msg):
    """Print one line `analyze.py: MSG` on stderr and exit with status 1."""
    msg = " ".join(str(msg).split())
    sys.stderr.write("%s: %s\n" % (PROG, msg))
    sys.exit(1)


# The libraries, imported by import_libs() once the command line and the
# file's header have been checked, so that those errors come fast.
np = pd = matplotlib = plt = stats = smf = anova_lm = patsy = None


def import_libs():
    """Import numpy, pandas, matplotlib (Agg backend, the rcParams below),
    scipy.stats, statsmodels and patsy into the module's globals; a missing
    one is fatal with a hint (the pyenv python3 first on PATH has none)."""
    global np, pd, matplotlib, plt, stats, smf, anova_lm, patsy
    try:
        import numpy as np
        import pandas as pd
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import matplotlib.ticker  # noqa: F401 -- used as matplotlib.ticker
        from scipy import stats
        import statsmodels.formula.api as smf
        from statsmodels.stats.anova import anova_lm
        import patsy
    except ImportError as e:
        fail("cannot import %s (run with Debian's /usr/bin/python3)" % e.name)
    matplotlib.rcParams.update(RCPARAMS)


# ---------------------------------------------------------------------------
# 1. Tuning knobs.
# ---------------------------------------------------------------------------

# Default of --tolerance, in percentage points of hit rate.  The recommended
# size of a depth is the smallest total cache whose (mean) hit rate is within
# this many points of the best hit rate seen at that depth.  Larger values
# recommend smaller caches; 0 recommends the size of the best hit rate.
DEFAULT_TOLERANCE_PP = 0.5

# Bytes in a kB for every size printed and plotted.  1000 (decimal kB, the
# unit assumed for the thesis's figures below); 1024 would print KiB, which
# makes every printed size about 2.4% smaller.
KB = 1000.0

# The thesis's recommended total cache size (kB) per depth, as the brief of
# this analysis quotes it: 9.6 kB at depth 5 through 25 kB at depth 10.  Only
# the two ends are known here; other depths print "n/a" in that column.
THESIS_RECOMMENDED_KB = {5: 9.6, 10: 25.0}

# Depths shown by the per-level hit-rate figure (the thesis's figures at
# depths 8, 9 and 10).  When none of them is in the file, the deepest
# PER_LEVEL_MAX_PANELS depths present are shown instead (with a note).
PER_LEVEL_DEPTHS = (8, 9, 10)
PER_LEVEL_MAX_PANELS = 3

# The thesis's per-level finding: every level <= FINDING_TOP_LEVEL hits
# nearly always, the leaf level (D-1) nearly never.  The check says it holds
# at a depth when the worst of those upper levels has a mean hit rate of at
# least FINDING_UPPER_MIN_PCT and the leaf level at most FINDING_LEAF_MAX_PCT.
# Raising the first or lowering the second makes the check stricter.
FINDING_TOP_LEVEL = 5
FINDING_UPPER_MIN_PCT = 95.0
FINDING_LEAF_MAX_PCT = 10.0

# Smallest residual degrees of freedom the ANOVA model must keep.  Terms are
# added (main effects first, then two-way interactions, in a fixed order)
# only while the design matrix stays of full rank and leaves at least this
# many residual df; a term that would not is left out with a note.  Larger
# values keep fewer interactions in small designs.
MIN_RESID_DF = 2

# Shapiro-Wilk is used on the residuals up to this many of them (scipy's
# p-value is approximate above 5000); D'Agostino-Pearson beyond.
SHAPIRO_MAX_N = 5000

# Most series a line figure draws.  A figure draws one line per scene, and
# one per (scene, lines) when `lines` varies, unless that makes more than
# MAX_SERIES lines; then `lines` is averaged over (with a note).
MAX_SERIES = 12

# Figure geometry: inches of one panel and the PNG resolution.  Fixed so the
# output is the same from run to run.
PANEL_W, PANEL_H = 5.0, 3.6
DPI = 100

# Seed of the hashes matplotlib puts in SVG ids; fixed for reproducible SVG.
SVG_HASHSALT = "octrace"

# The columns a results file must have.  The factor columns other than scene
# and depth may be missing (a factor absent from the file has one level).
REQUIRED = ["scene", "depth", "unit", "level", "accesses", "hits", "misses",
            "hit_rate", "osm_reads", "naive_reads", "cache_bytes"]
NUMERIC_REQUIRED = ["depth", "accesses", "hits", "misses", "hit_rate",
                    "osm_reads", "naive_reads", "cache_bytes"]
NUMERIC_OPTIONAL = ["compulsory", "capacity", "conflict", "osm_bytes",
                    "hit_rate_err"]

# The design's factor columns, in the order tables list them.  `config` is a
# factor only when it varies within one combination of the others.
FACTORS = ["scene", "depth", "res", "tile", "units", "assign", "traversal",
           "precision", "camera", "preset", "lines", "ways", "policy",
           "line_nodes", "index"]

# Label of an empty factor value (e.g. `lines` of the naive preset).
NONE_LABEL = "none"

# matplotlib settings of every figure (import_libs applies them).
RCPARAMS = {
    "svg.hashsalt": SVG_HASHSALT,
    "svg.fonttype": "path",
    "figure.dpi": DPI,
    "savefig.dpi": DPI,
    "font.size": 9,
    "axes.grid": True,
    "grid.alpha": 0.3,
}

# ---------------------------------------------------------------------------
# 2. Helpers.
# ---------------------------------------------------------------------------


class Skip(Exception):
    """Raised by a figure or table that the data cannot support; the
    message goes to the notes of summary.md."""


def natural_key(s):
    """Sort key of a level label: digit runs compare as numbers, so
    640x480 < 1920x1080 and 2 < 10; the empty label sorts first."""
    s = str(s)
    parts = re.findall(r"\d+|\D+", s)
    return tuple((0, int(p), "") if p.isdigit() else (1, 0, p) for p in parts)


def sorted_levels(values):
    """The distinct values of an iterable, in natural order."""
    return sorted(set(values), key=natural_key)


def atomic_write(path, write):
    """Create PATH atomically: write(fileobj) fills a temporary file in the
    same directory, which then replaces PATH.  The temporary file is
    removed on any failure."""
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=d, prefix=".analyze.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def write_text(path, text):
    """Write a text file atomically (UTF-8)."""
    atomic_write(path, lambda f: f.write(text.encode("utf-8")))


def save_figure(fig, outdir, name):
    """Save FIG as DIR/NAME.png and DIR/NAME.svg, atomically and without
    timestamps or version strings in their metadata, then close it."""
    try:
        fig.tight_layout()
        atomic_write(os.path.join(outdir, name + ".png"),
                     lambda f: fig.savefig(f, format="png",
                                           metadata={"Software": None}))
        atomic_write(os.path.join(outdir, name + ".svg"),
                     lambda f: fig.savefig(f, format="svg",
                                           metadata={"Date": None,
                                                     "Creator": None}))
    finally:
        plt.close(fig)


def fmt_num(x, digits=4):
    """A number for a table: %g with DIGITS significant digits, "n/a" for
    NaN or None."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return "%.*g" % (digits, x)


def fmt_p(p):
    """A p-value for a table."""
    if p is None or not math.isfinite(p):
        return "n/a"
    if p < 1e-16:
        return "<1e-16"
    return "%.3g" % p


def md_table(header, rows):
    """A Markdown table of HEADER (list of str) and ROWS (lists of str)."""
    out = ["| " + " | ".join(header) + " |",
           "|" + "|".join("---" for _ in header) + "|"]
    for r in rows:
        out.append("| " + " | ".join(str(c) for c in r) + " |")
    return "\n".join(out)


def gmean(x):
    """Geometric mean of the positive values of X (NaN when none)."""
    x = np.asarray(x, dtype=float)
    x = x[x > 0]
    return float(np.exp(np.mean(np.log(x)))) if len(x) else float("nan")


def grid(n):
    """Rows and columns of a panel grid for N panels (at most 3 a row)."""
    cols = min(3, max(1, n))
    return (n + cols - 1) // cols, cols


def panels(n):
    """A figure of N panels; returns (fig, flat list of N axes), the unused
    axes of the grid hidden."""
    r, c = grid(n)
    fig, axes = plt.subplots(r, c, figsize=(PANEL_W * c, PANEL_H * r),
                             squeeze=False)
    flat = list(axes.flat)
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


# ---------------------------------------------------------------------------
# 3. Loading.
# ---------------------------------------------------------------------------


def open_text(path):
    """A results file as text: RESULTS.csv, or RESULTS.csv.gz (how the
    committed studies are kept small); pandas reads both the same way."""
    if path.endswith(".gz"):
        return gzip.open(path, "rt", newline="", encoding="utf-8")
    return open(path, newline="", encoding="utf-8")


def check_header(path):
    """Check, with the csv module only (before the heavy imports), that
    PATH is a readable, non-empty file whose header has every REQUIRED
    column.  Any problem is fatal (fail())."""
    if not os.path.exists(path):
        fail("%s: no such file" % path)
    if os.path.isdir(path):
        fail("%s: is a directory" % path)
    try:
        with open_text(path) as f:
            header = next(csv.reader(f), None)
    except UnicodeDecodeError:
        fail("%s: not a valid CSV (not UTF-8 text)" % path)
    except (EOFError, gzip.BadGzipFile) as e:
        fail("%s: not a valid gzip file (%s)" % (path, e))
    except csv.Error as e:
        fail("%s: not a valid CSV (%s)" % (path, e))
    except OSError as e:
        fail("%s: %s" % (path, e.strerror or e))
    if header is None:
        fail("%s: empty file" % path)
    header = [c.strip() for c in header]
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        fail("%s: missing required column%s: %s"
             % (path, "s" if len(missing) > 1 else "", ", ".join(missing)))


def load(path):
    """Read the results CSV at PATH into a DataFrame: every column as text
    (stripped), the numeric columns converted, factor labels with empty
    values replaced by NONE_LABEL.  Any problem is fatal (fail())."""
    try:
        # Blank lines are read (as rows of empty fields, dropped below) so
        # that the index keeps the file's line numbers for the errors.
        df = pd.read_csv(path, dtype=str, keep_default_na=False,
                         na_filter=False, skipinitialspace=True,
                         skip_blank_lines=False)
    except pd.errors.EmptyDataError:
        fail("%s: empty file" % path)
    except pd.errors.ParserError as e:
        fail("%s: not a valid CSV (%s)" % (path, str(e).strip().splitlines()[-1]))
    except UnicodeDecodeError:
        fail("%s: not a valid CSV (not UTF-8 text)" % path)
    except OSError as e:
        fail("%s: %s" % (path, e.strerror or e))
    df.columns = [c.strip() for c in df.columns]
    missing = [c for c in REQUIRED if c not in df.columns]
    if missing:
        fail("%s: missing required column%s: %s"
             % (path, "s" if len(missing) > 1 else "", ", ".join(missing)))
    for c in df.columns:
        df[c] = df[c].str.strip()
    df = df[~(df == "").all(axis=1)]
    if len(df) == 0:
        fail("%s: no data rows" % path)
    line = df.index.to_numpy() + 2  # the file's line of each row
    for c in NUMERIC_REQUIRED + [c for c in NUMERIC_OPTIONAL if c in df.columns]:
        v = pd.to_numeric(df[c], errors="coerce")
        bad = v.isna() & ((df[c] != "") | (c in NUMERIC_REQUIRED))
        if bad.any():
            i = int(np.flatnonzero(bad.to_numpy())[0])
            fail("%s: line %d: column %s: '%s' is not a number"
                 % (path, line[i], c, df[c].iloc[i]))
        df[c] = v
    if (df["depth"] != df["depth"].round()).any():
        i = int(np.flatnonzero((df["depth"] != df["depth"].round()).to_numpy())[0])
        fail("%s: line %d: column depth: '%s' is not an integer"
             % (path, line[i], df["depth"].iloc[i]))
    df["depth"] = df["depth"].astype(int)
    for c in FACTORS:
        if c in df.columns and c != "depth":
            df[c] = df[c].where(df[c] != "", NONE_LABEL)
    return df


def lvl_rows(df):
    """The per-level rows of DF (level a non-negative integer), with an
    integer column `lvl`."""
    m = df["level"].str.fullmatch(r"\d+")
    out = df[m].copy()
    out["lvl"] = out["level"].astype(int)
    return out


def not_naive(df):
    """DF without the rows of the naive preset (no cache at all)."""
    if "preset" in df.columns:
        return df[df["preset"] != "naive"]
    return df


# ---------------------------------------------------------------------------
# 4. The design.
# ---------------------------------------------------------------------------


def design(tot, notes):
    """Find the factors of the design in the total rows TOT.  Returns
    (present, varying, model_factors): the factor columns in the file, the
    ones with more than one level, and those the models use -- varying
    factors less the ones aliased with an earlier factor (the same
    partition of the rows, e.g. `preset` against `lines`), plus `config`
    when it varies within one combination of the others."""
    present = [c for c in FACTORS if c in tot.columns]
    absent = [c for c in FACTORS if c not in tot.columns]
    if absent:
        notes.append("Factor columns absent from the file (one level each): "
                     + ", ".join(absent) + ".")
    varying = [c for c in present if tot[c].nunique() > 1]
    if "config" in tot.columns and tot["config"].nunique() > 1:
        keys = varying if varying else None
        if keys is None or tot.groupby(keys)["config"].nunique().max() > 1:
            varying.append("config")
            present.append("config")
    model = []
    codes = {}
    # Aliases resolve in favour of the design's own factors: preset and
    # config (names of cache designs) come last.
    for c in sorted(varying, key=lambda c: c in ("preset", "config")):
        code = tuple(pd.factorize(tot[c].astype(str))[0])
        if code in codes:
            notes.append("Factor `%s` is aliased with `%s` (the same partition "
                         "of the points); the models use `%s` only."
                         % (c, codes[code], codes[code]))
            continue
        codes[code] = c
        model.append(c)
    model.sort(key=present.index)
    return present, varying, model


# ---------------------------------------------------------------------------
# 5. Statistics.
# ---------------------------------------------------------------------------


def term_name(t):
    """The display name of a patsy term: C(f_scene):C(f_depth) -> scene:depth."""
    return re.sub(r"C\(f_(\w+)\)", r"\1", t)


def anova(data, response, factors, notes, label):
    """Factorial ANOVA of column RESPONSE of DATA on FACTORS (categorical).

    1. Keep the rows with a finite response; give up (None) when fewer
       than 3 rows, no factor, or a constant response.
    2. Add main effects, then two-way interactions in table order, each
       only if the design matrix stays of full rank and keeps at least
       MIN_RESID_DF residual df (notes say which were left out).
    3. Fit OLS and take anova_lm type 2 (type 1 if type 2 fails).
    4. Effect sizes: eta^2 = SS / SS_total (SS_total about the mean),
       partial eta^2 = SS / (SS + SS_residual).
    5. Residual check: Shapiro-Wilk (n <= SHAPIRO_MAX_N) or D'Agostino.

    Returns a dict (formula, table rows, r2, normality test, fitted and
    residual arrays, n) or None."""
    # 1.
    d = data[[response] + factors].copy()
    d = d[np.isfinite(d[response])]
    n = len(d)
    if not factors:
        notes.append("ANOVA of %s skipped: no factor varies." % label)
        return None
    if n < 3:
        notes.append("ANOVA of %s skipped: only %d rows." % (label, n))
        return None
    if float(d[response].var()) == 0.0:
        notes.append("ANOVA of %s skipped: the response is constant." % label)
        return None
    for f in factors:
        d["f_" + f] = d[f].astype(str)

    # 2.
    def fits(terms):
        X = patsy.dmatrix("1 + " + " + ".join(terms), d, return_type="matrix")
        p = X.shape[1]
        return np.linalg.matrix_rank(np.asarray(X)) == p and n - p >= MIN_RESID_DF

    terms, left_out = [], []
    mains = []
    for f in factors:
        t = "C(f_%s)" % f
        if fits(terms + [t]):
            terms.append(t)
            mains.append(f)
        else:
            left_out.append(f)
    for a, b in itertools.combinations(mains, 2):
        t = "C(f_%s):C(f_%s)" % (a, b)
        if fits(terms + [t]):
            terms.append(t)
        else:
            left_out.append("%s:%s" % (a, b))
    if not terms:
        notes.append("ANOVA of %s skipped: no term is estimable (%d rows)."
                     % (label, n))
        return None
    if left_out:
        notes.append("ANOVA of %s: terms left out (aliased, or too few residual "
                     "df to estimate them): %s." % (label, ", ".join(left_out)))

    # 3.
    formula = "%s ~ %s" % (response, " + ".join(terms))
    model = smf.ols(formula, data=d).fit()
    typ = 2
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            table = anova_lm(model, typ=2)
    except Exception as e:  # noqa: BLE001 -- statsmodels raises many kinds
        notes.append("ANOVA of %s: type 2 failed (%s); type 1 (sequential) "
                     "sums of squares instead." % (label, e))
        typ = 1
        table = anova_lm(model, typ=1)

    # 4.
    y = d[response].to_numpy(dtype=float)
    ss_total = float(((y - y.mean()) ** 2).sum())
    ss_res = float(table.loc["Residual", "sum_sq"])
    rows = []
    for name, r in table.iterrows():
        ss = float(r["sum_sq"])
        is_res = name == "Residual"
        rows.append({
            "term": "Residual" if is_res else term_name(name),
            "df": float(r["df"]),
            "ss": ss,
            "F": float(r.get("F", float("nan"))),
            "p": float(r.get("PR(>F)", float("nan"))),
            "eta2": ss / ss_total if ss_total > 0 else float("nan"),
            "peta2": (float("nan") if is_res or ss + ss_res <= 0
                      else ss / (ss + ss_res)),
        })

    # 5.
    resid = model.resid.to_numpy(dtype=float)
    norm = None
    if np.ptp(resid) > 1e-12 * max(1.0, float(np.abs(y).max())):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if n <= SHAPIRO_MAX_N:
                w, p = stats.shapiro(resid)
                norm = ("Shapiro-Wilk", "W", float(w), float(p))
            elif n >= 8:
                k2, p = stats.normaltest(resid)
                norm = ("D'Agostino-Pearson", "K2", float(k2), float(p))
    return {"label": label, "formula": term_name(formula), "typ": typ,
            "rows": rows, "r2": float(model.rsquared), "n": n,
            "norm": norm, "fitted": model.fittedvalues.to_numpy(dtype=float),
            "resid": resid}


def anova_md(res):
    """The Markdown of one ANOVA result (table, fit, residual test)."""
    rows = []
    for r in res["rows"]:
        res_row = r["term"] == "Residual"
        rows.append([r["term"], fmt_num(r["df"]), fmt_num(r["ss"]),
                     "" if res_row else fmt_num(r["F"]),
                     "" if res_row else fmt_p(r["p"]),
                     fmt_num(r["eta2"], 3),
                     "" if res_row else fmt_num(r["peta2"], 3)])
    out = ["Model: `%s` (OLS, all factors categorical, type %d sums of "
           "squares), n = %d, R^2 = %s." % (res["formula"], res["typ"],
                                            res["n"], fmt_num(res["r2"], 4)),
           "",
           md_table(["term", "df", "sum sq", "F", "p", "eta^2", "partial eta^2"],
                    rows),
           ""]
    if res["norm"]:
        name, sym, s, p = res["norm"]
        out.append("Residual normality (%s): %s = %s, p = %s%s." % (
            name, sym, fmt_num(s), fmt_p(p),
            " -- the residuals are not normal at the 5% level, read the "
            "F tests with care (Kruskal-Wallis below does not assume "
            "normality)" if p < 0.05 else ""))
    else:
        out.append("Residual normality: not tested (residuals all zero).")
    return "\n".join(out)


def kruskal(data, response, factors, notes, label):
    """Kruskal-Wallis H test of RESPONSE across the levels of each factor
    of FACTORS (the other factors pooled), with epsilon squared
    E^2 = H / (n - 1) (Tomczak and Tomczak 2014) as effect size.  Returns
    the table rows (lists of str); factors where the test cannot run are
    noted and left out."""
    d = data[np.isfinite(data[response])]
    rows = []
    for f in factors:
        levels = sorted_levels(d[f].astype(str))
        groups = [d[response][d[f].astype(str) == lv].to_numpy(dtype=float)
                  for lv in levels]
        groups = [g for g in groups if len(g)]
        n = sum(len(g) for g in groups)
        if len(groups) < 2:
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                h, p = stats.kruskal(*groups)
        except ValueError as e:
            notes.append("Kruskal-Wallis of %s across %s skipped: %s."
                         % (label, f, e))
            continue
        if not math.isfinite(h):
            notes.append("Kruskal-Wallis of %s across %s skipped: all values "
                         "identical." % (label, f))
            continue
        rows.append([f, str(len(groups)), str(n), fmt_num(h), str(len(groups) - 1),
                     fmt_p(p), fmt_num(h / (n - 1), 3)])
    return rows


# ---------------------------------------------------------------------------
# 6. Figures.  Each returns a one-line description or raises Skip.
# ---------------------------------------------------------------------------


def series_cols(df, notes, fig):
    """The columns whose combinations are the series of a line figure:
    scene, plus lines when it varies and the count stays <= MAX_SERIES."""
    cols = ["scene"]
    if "lines" in df.columns and df["lines"].nunique() > 1:
        if df["scene"].nunique() * df["lines"].nunique() <= MAX_SERIES:
            cols.append("lines")
        else:
            notes.append("%s: averaged over `lines` (too many series)." % fig)
    return cols


def series_label(cols, key):
    """Legend label of one series."""
    key = key if isinstance(key, tuple) else (key,)
    return ", ".join(str(v) if c == "scene" else "%s=%s" % (c, v)
                     for c, v in zip(cols, key))


def sorted_groups(df, cols):
    """groupby(COLS) of DF in natural order of the keys."""
    g = list(df.groupby(cols[0] if len(cols) == 1 else cols, sort=False))
    g.sort(key=lambda kv: tuple(natural_key(k) for k in
                                (kv[0] if isinstance(kv[0], tuple) else (kv[0],))))
    return g


def fig_osm_reads(tot, outdir, notes):
    """OsM reads of the naive system against the proposed caches, per scene
    and resolution (grouped bars, log y), one panel per depth.  Naive =
    naive_reads, proposed = osm_reads of the non-naive configs; both are
    geometric means over the other factors."""
    prop = not_naive(tot)
    depths = sorted(tot["depth"].unique())
    has_res = "res" in tot.columns and tot["res"].nunique() > 1
    cats = ["scene", "res"] if has_res else ["scene"]
    fig, axes = panels(len(depths))
    for ax, dep in zip(axes, depths):
        t = tot[tot["depth"] == dep]
        p = prop[prop["depth"] == dep]
        keys = sorted_groups(t, cats)
        labels, naive, ours = [], [], []
        for k, g in keys:
            k = k if isinstance(k, tuple) else (k,)
            labels.append("\n".join(str(v) for v in k))
            naive.append(gmean(g["naive_reads"]))
            m = np.ones(len(p), dtype=bool)
            for c, v in zip(cats, k):
                m &= (p[c] == v).to_numpy()
            ours.append(gmean(p["osm_reads"][m]) if m.any() else float("nan"))
        x = np.arange(len(labels))
        ax.bar(x - 0.2, naive, 0.4, label="naive", color="#888888")
        ax.bar(x + 0.2, ours, 0.4, label="proposed (cached)", color="#1f77b4")
        ax.set_xticks(x)
        ax.set_xticklabels(labels)
        ax.set_yscale("log")
        ax.set_title("depth %d" % dep)
        ax.set_ylabel("OsM reads")
        ax.legend(fontsize=7)
    save_figure(fig, outdir, "osm_reads_naive_vs_proposed")
    if prop.empty:
        notes.append("osm_reads_naive_vs_proposed: no non-naive config; only "
                     "the naive bars are drawn.")
    return ("OsM reads per run, naive (every read goes to the OsM) against "
            "the proposed caches, per scene%s, one panel per depth; log y; "
            "geometric mean over the other factors."
            % (" and resolution" if has_res else ""))


def fig_hit_by_depth(tot, outdir, notes):
    """Total hit rate against depth, one line per scene (and lines)."""
    t = not_naive(tot)
    if t.empty:
        raise Skip("no total row of a config with a cache.")
    if t["depth"].nunique() < 2:
        raise Skip("depth has one level.")
    cols = series_cols(t, notes, "hit_rate_by_depth")
    fig, (ax,) = panels(1)
    for k, g in sorted_groups(t, cols):
        m = g.groupby("depth")["hit_rate"].mean().sort_index()
        ax.plot(m.index, 100 * m.to_numpy(), marker="o", label=series_label(cols, k))
    ax.set_xlabel("depth (voxel level D)")
    ax.set_ylabel("hit rate, total (%)")
    ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    ax.legend(fontsize=7)
    save_figure(fig, outdir, "hit_rate_by_depth")
    return ("Total hit rate (level total) against depth, one line per %s; "
            "mean over the other factors." % " and ".join(cols))


def fig_tile(tot, outdir, notes):
    """The effect of tile size: OsM reads (log) and total hit rate against
    the tile edge, one line per scene."""
    t = not_naive(tot)
    if t.empty:
        raise Skip("no total row of a config with a cache.")
    if "tile" not in t.columns or t["tile"].nunique() < 2:
        raise Skip("tile has one level.")
    tiles = sorted_levels(t["tile"])
    pos = {v: i for i, v in enumerate(tiles)}
    fig, (a1, a2) = panels(2)
    for k, g in sorted_groups(t, ["scene"]):
        o = g.groupby("tile")["osm_reads"].apply(gmean)
        h = g.groupby("tile")["hit_rate"].mean()
        ks = sorted(o.index, key=natural_key)
        xs = [pos[v] for v in ks]
        a1.plot(xs, [o[v] for v in ks], marker="o", label=str(k))
        a2.plot(xs, [100 * h[v] for v in ks], marker="o", label=str(k))
    for ax in (a1, a2):
        ax.set_xticks(range(len(tiles)))
        ax.set_xticklabels(["%sx%s" % (v, v) for v in tiles])
        ax.set_xlabel("tile (pixels)")
        ax.legend(fontsize=7)
    a1.set_yscale("log")
    a1.set_ylabel("OsM reads")
    a2.set_ylabel("hit rate, total (%)")
    save_figure(fig, outdir, "tile_effect")
    return ("Effect of the tile size: OsM reads (left, log y, geometric mean) "
            "and total hit rate (right, mean) against the tile, one line per "
            "scene, over the other factors.")


def fig_policy_ways(tot, outdir, notes):
    """Associativity and policy: OsM reads against ways, one line per
    policy (OPT, when present, is the bound), one panel per line size."""
    t = not_naive(tot)
    if t.empty:
        raise Skip("no total row of a config with a cache.")
    if "ways" not in t.columns or t["ways"].nunique() < 2:
        raise Skip("ways has one level.")
    ways = sorted_levels(t["ways"])
    pos = {v: i for i, v in enumerate(ways)}
    sizes = sorted_levels(t["line_nodes"]) if "line_nodes" in t.columns else [None]
    fig, axes = panels(len(sizes))
    for ax, ln in zip(axes, sizes):
        g0 = t if ln is None else t[t["line_nodes"] == ln]
        for k, g in sorted_groups(g0, ["policy"]):
            o = g.groupby("ways")["osm_reads"].apply(gmean)
            ks = sorted(o.index, key=lambda v: pos[v])
            style = "k--" if str(k) == "opt" else "-"
            ax.plot([pos[v] for v in ks], [o[v] for v in ks], style, marker="o",
                    label=str(k))
        ax.set_xticks(range(len(ways)))
        ax.set_xticklabels([str(v) for v in ways])
        ax.set_xlabel("ways")
        ax.set_ylabel("OsM reads")
        if ln is not None:
            ax.set_title("%s-node lines" % ln, fontsize=9)
        ax.legend(fontsize=7)
    save_figure(fig, outdir, "policy_ways")
    return ("OsM reads (geometric mean over the other factors) against the "
            "associativity, one line per replacement policy (OPT dashed: the "
            "bound), one panel per line size.")


def fig_per_level(lv, outdir, notes):
    """Hit rate per level at depths 8, 9 and 10, one panel per depth."""
    present = sorted(lv["depth"].unique())
    depths = [d for d in PER_LEVEL_DEPTHS if d in present]
    if not present:
        raise Skip("no per-level rows with a cache.")
    if not depths:
        depths = present[-PER_LEVEL_MAX_PANELS:]
        notes.append("hit_rate_per_level: none of depths %s in the file; "
                     "showing depths %s instead."
                     % (", ".join(map(str, PER_LEVEL_DEPTHS)),
                        ", ".join(map(str, depths))))
    cols = series_cols(lv, notes, "hit_rate_per_level")
    fig, axes = panels(len(depths))
    for ax, dep in zip(axes, depths):
        t = lv[lv["depth"] == dep]
        for k, g in sorted_groups(t, cols):
            m = g.groupby("lvl")["hit_rate"].mean().sort_index()
            ax.plot(m.index, 100 * m.to_numpy(), marker="o",
                    label=series_label(cols, k))
        ax.axvline(dep - 1, color="#999999", linestyle=":", linewidth=1)
        ax.set_title("depth %d (leaf level %d dotted)" % (dep, dep - 1))
        ax.set_xlabel("level")
        ax.set_ylabel("hit rate (%)")
        ax.set_ylim(-3, 103)
        ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
        ax.legend(fontsize=7)
    save_figure(fig, outdir, "hit_rate_per_level")
    return ("Hit rate per level at depth%s %s, one line per %s; mean over the "
            "other factors; bypassed and unread levels left out."
            % ("s" if len(depths) > 1 else "", ", ".join(map(str, depths)),
               " and ".join(cols)))


def fig_reads_per_node(lv_all, outdir, notes):
    """Reads per distinct node address per level: accesses / compulsory
    misses of the level rows (compulsory = first references = distinct
    lines of that cache), or accesses / misses of levels decided `fits` or
    `infinite` (whose misses are the distinct lines) when the 3C columns
    are empty.  Lines of 1 node are preferred (then a line is a node);
    rows are de-duplicated per trace (the counts do not depend on the
    cache).  One panel per scene, one line per depth, log y."""
    d = lv_all[lv_all["accesses"] > 0].copy()
    note = ""
    if "line_nodes" in d.columns and d["line_nodes"].nunique() > 1:
        if (d["line_nodes"] == "1").any():
            d = d[d["line_nodes"] == "1"]
        else:
            d = d[d["line_nodes"] == sorted_levels(d["line_nodes"])[0]]
    if "line_nodes" in d.columns and len(d) and (d["line_nodes"] != "1").all():
        note = " (lines of %s nodes: reads per distinct line)" % d["line_nodes"].iloc[0]
    comp = d["compulsory"] if "compulsory" in d.columns else pd.Series(np.nan, index=d.index)
    how = d["how"] if "how" in d.columns else pd.Series("", index=d.index)
    distinct = comp.where(comp.notna(),
                          d["misses"].where(how.isin(["fits", "infinite"])))
    d["distinct"] = distinct
    d = d[d["distinct"] > 0]
    if d.empty:
        raise Skip("no level row has a distinct-line count "
                   "(compulsory empty and no fits/infinite level).")
    key = ["trace_key"] if "trace_key" in d.columns else ["scene", "depth"]
    if "line_nodes" in d.columns:
        key = key + ["line_nodes"]
    d = d.drop_duplicates(subset=key + ["lvl"])
    d["rpn"] = d["accesses"] / d["distinct"]
    scenes = sorted_levels(d["scene"])
    fig, axes = panels(len(scenes))
    for ax, sc in zip(axes, scenes):
        t = d[d["scene"] == sc]
        for dep, g in sorted(t.groupby("depth"), key=lambda kv: kv[0]):
            m = g.groupby("lvl")["rpn"].mean().sort_index()
            ax.plot(m.index, m.to_numpy(), marker=".", label="depth %d" % dep)
        ax.set_yscale("log")
        ax.set_title(str(sc))
        ax.set_xlabel("level")
        ax.set_ylabel("reads per distinct node" if not note else "reads per distinct line")
        ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
        ax.legend(fontsize=7)
    save_figure(fig, outdir, "reads_per_node")
    return ("Accesses per node address: reads per distinct node%s per level "
            "= accesses / compulsory misses of the level rows (first "
            "references; in unit `all` rows summed over the units' private "
            "caches), one panel per scene, one line per depth, log y; mean "
            "over traces." % note)


def recommended_sizes(tot, tol_pp, unit, notes):
    """The recommended total cache size per depth.

    1. Take the non-naive total rows with cache_bytes > 0.
    2. Per depth, the mean hit rate at each distinct cache_bytes (the
       curve of fig_cache_size).
    3. best = the highest mean; the recommendation is the smallest size
       whose mean hit rate >= best - tol_pp/100.
    4. The same size per unit (UNIT is the --only-unit value), NaN when
       the unit count is unknown or differs between the rows.

    Returns (curves {depth: Series hit_rate by cache_bytes}, table rows as
    dicts with depth, sizes, best, kb, hit, kb_unit)."""
    t = not_naive(tot)
    t = t[t["cache_bytes"] > 0]
    curves, rows = {}, []
    for dep in sorted(t["depth"].unique()):
        c = (t[t["depth"] == dep].groupby("cache_bytes")["hit_rate"].mean()
             .sort_index())
        curves[dep] = c
        best = float(c.max())
        ok = c[c >= best - tol_pp / 100.0 - 1e-12]
        size = float(ok.index[0])
        # 4. The size per unit: unit rows are per unit already; `all` rows
        #    count every unit, so divide by `units` when the rows at that
        #    size agree on it.
        at = t[(t["depth"] == dep) & (t["cache_bytes"] == size)]
        per_unit = float("nan")
        if unit != "all":
            per_unit = size / KB
        elif "units" in at.columns and at["units"].nunique() == 1:
            nu = pd.to_numeric(at["units"].iloc[0], errors="coerce")
            if nu > 0:
                per_unit = size / KB / nu
        rows.append({"depth": int(dep), "sizes": len(c), "best": best,
                     "kb": size / KB, "hit": float(c[size]),
                     "kb_unit": per_unit})
    if not rows:
        notes.append("Recommended sizes: no total row with cache_bytes > 0.")
    return curves, rows


def fig_cache_size(curves, rec, outdir, notes):
    """Total hit rate against total cache size (kB, log x), one curve per
    depth, the recommended size of each depth marked."""
    if not curves:
        raise Skip("no total row with cache_bytes > 0.")
    if all(len(c) < 2 for c in curves.values()):
        notes.append("hit_rate_vs_cache_size: one cache size per depth; the "
                     "curve is one point per depth and the recommendation "
                     "is that size.")
    fig, (ax,) = panels(1)
    recd = {r["depth"]: r for r in rec}
    for dep in sorted(curves):
        c = curves[dep]
        line, = ax.plot(c.index / KB, 100 * c.to_numpy(), marker="o",
                        label="depth %d" % dep)
        r = recd[dep]
        ax.plot([r["kb"]], [100 * r["hit"]], marker="*", markersize=12,
                color=line.get_color(), linestyle="none")
    ax.set_xscale("log")
    ax.set_xlabel("total cache size (kB, cache_bytes of the total rows)")
    ax.set_ylabel("hit rate, total (%)")
    ax.legend(fontsize=7)
    save_figure(fig, outdir, "hit_rate_vs_cache_size")
    return ("Total hit rate against total cache size (cache_bytes of the "
            "total rows, log x), one curve per depth, mean over the other "
            "factors at each size; a star marks the recommended size.")


def fig_residuals(res, outdir, name):
    """QQ plot and residuals against fitted values of one ANOVA model."""
    fig, (a1, a2) = panels(2)
    (osm, osr), (slope, icpt, _) = stats.probplot(res["resid"], dist="norm")
    a1.plot(osm, osr, ".", color="#1f77b4")
    a1.plot(osm, slope * osm + icpt, "-", color="#d62728", linewidth=1)
    a1.set_xlabel("theoretical normal quantiles")
    a1.set_ylabel("ordered residuals")
    a1.set_title("QQ plot, %s" % res["label"])
    a2.plot(res["fitted"], res["resid"], ".", color="#1f77b4")
    a2.axhline(0, color="#d62728", linewidth=1)
    a2.set_xlabel("fitted")
    a2.set_ylabel("residual")
    a2.set_title("residuals vs fitted, %s" % res["label"])
    save_figure(fig, outdir, name)
    return ("ANOVA residual check of %s: normal QQ plot (left) and residuals "
            "against fitted values (right)." % res["label"])


# ---------------------------------------------------------------------------
# 7. Per-level table.
# ---------------------------------------------------------------------------


def per_level(lv):
    """Mean hit rate (%) per level per depth, and the check of the thesis's
    finding per depth.  Returns (markdown table, check rows)."""
    if lv.empty:
        return None, []
    depths = sorted(lv["depth"].unique())
    piv = lv.groupby(["lvl", "depth"])["hit_rate"].mean().mul(100)
    levels = sorted(lv["lvl"].unique())
    rows = []
    for L in levels:
        rows.append([str(L)] + [("%.2f" % piv[(L, dp)]) if (L, dp) in piv.index
                                else "" for dp in depths])
    table = md_table(["level"] + ["D=%d" % dp for dp in depths], rows)
    checks = []
    for dp in depths:
        upper = [L for L in range(0, min(FINDING_TOP_LEVEL, dp - 2) + 1)
                 if (L, dp) in piv.index]
        worst = min(piv[(L, dp)] for L in upper) if upper else float("nan")
        leaf = piv[(dp - 1, dp)] if (dp - 1, dp) in piv.index else float("nan")
        holds = "n/a"
        if math.isfinite(worst) and math.isfinite(leaf):
            holds = "yes" if (worst >= FINDING_UPPER_MIN_PCT and
                              leaf <= FINDING_LEAF_MAX_PCT) else "no"
        checks.append([str(dp),
                       ("0-%d" % upper[-1]) if upper else "none",
                       fmt_num(worst, 4), str(dp - 1), fmt_num(leaf, 4), holds])
    return table, checks


# ---------------------------------------------------------------------------
# 8. main.
# ---------------------------------------------------------------------------


def parse_args(argv):
    """The command line (argparse exits 2 on a bad one)."""
    ap = argparse.ArgumentParser(
        prog=PROG, description="Statistics and figures of a sweep's results CSV.")
    ap.add_argument("results", metavar="RESULTS.csv", help="the sweep's results file")
    ap.add_argument("-o", dest="outdir", metavar="DIR", required=True,
                    help="output directory (created when missing)")
    ap.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE_PP,
                    metavar="PP",
                    help="hit-rate tolerance of the recommended size, in "
                         "percentage points (default %g)" % DEFAULT_TOLERANCE_PP)
    ap.add_argument("--only-unit", default="all", metavar="UNIT",
                    help="the unit rows analysed: `all` (default, summed over "
                         "units) or a unit number")
    a = ap.parse_args(argv)
    if not math.isfinite(a.tolerance) or a.tolerance < 0:
        ap.error("--tolerance: must be a finite number >= 0")
    return a


def main(argv):
    """Run the whole analysis:

    1. parse the command line, check the file's header, import the
       libraries, load the file and select the --only-unit rows;
    2. create DIR (only now, so a bad input leaves nothing behind);
    3. the design, then per response (total hit rate, log10 OsM reads)
       the ANOVA, its residual figure and the Kruskal-Wallis table;
    4. the recommended sizes and the figures (skipped ones noted);
    5. summary.md, last, so it exists only after a complete run."""
    # 1.
    a = parse_args(argv)
    path, outdir = a.results, a.outdir
    check_header(path)
    import_libs()
    df = load(path)
    unit = a.only_unit.strip()
    sel = df[df["unit"] == unit]
    if sel.empty:
        fail("%s: no rows with unit '%s' (units in the file: %s)"
             % (path, unit, ", ".join(sorted_levels(df["unit"]))))
    tot = sel[sel["level"] == "total"].copy()
    if tot.empty:
        fail("%s: no rows with level 'total' for unit '%s'" % (path, unit))
    # 2.
    try:
        os.makedirs(outdir, exist_ok=True)
    except OSError as e:
        fail("%s: cannot create the output directory (%s)"
             % (outdir, e.strerror or e))
    if not os.access(outdir, os.W_OK):
        fail("%s: output directory not writable" % outdir)

    notes, figures = [], []
    present, varying, factors = design(tot, notes)
    lv_all = lvl_rows(sel)
    lv = not_naive(lv_all)
    lv = lv[lv["accesses"] > 0]
    if "how" in lv.columns:
        lv = lv[lv["how"] != "bypass"]

    # 3.
    tot["log10_osm_reads"] = np.where(tot["osm_reads"] > 0,
                                      np.log10(tot["osm_reads"].clip(lower=1)),
                                      np.nan)
    if (tot["osm_reads"] <= 0).any():
        notes.append("%d total rows with 0 OsM reads are left out of the "
                     "log10(OsM reads) analysis." % int((tot["osm_reads"] <= 0).sum()))
    responses = [("hit_rate", "hit rate (total)", "anova_residuals_hit_rate"),
                 ("log10_osm_reads", "log10(OsM reads)",
                  "anova_residuals_log10_osm_reads")]
    stat_md = []
    for col, label, figname in responses:
        res = anova(tot, col, factors, notes, label)
        stat_md.append("### ANOVA of %s\n" % label)
        if res is None:
            stat_md.append("Not computed (see the notes).\n")
        else:
            stat_md.append(anova_md(res) + "\n")
            try:
                figures.append((figname, fig_residuals(res, outdir, figname)))
            except OSError as e:
                fail("%s: cannot write %s (%s)" % (outdir, figname, e.strerror or e))
        kw = kruskal(tot, col, factors, notes, label)
        stat_md.append("### Kruskal-Wallis of %s\n" % label)
        if kw:
            stat_md.append("H test across the levels of each factor (other "
                           "factors pooled); epsilon^2 = H / (n - 1).\n")
            stat_md.append(md_table(["factor", "levels", "n", "H", "df", "p",
                                     "epsilon^2"], kw) + "\n")
        else:
            stat_md.append("Not computed (no factor with two or more levels "
                           "and varying values).\n")

    # 4.
    curves, rec = recommended_sizes(tot, a.tolerance, unit, notes)
    jobs = [("osm_reads_naive_vs_proposed", lambda: fig_osm_reads(tot, outdir, notes)),
            ("hit_rate_by_depth", lambda: fig_hit_by_depth(tot, outdir, notes)),
            ("tile_effect", lambda: fig_tile(tot, outdir, notes)),
            ("policy_ways", lambda: fig_policy_ways(tot, outdir, notes)),
            ("hit_rate_per_level", lambda: fig_per_level(lv, outdir, notes)),
            ("reads_per_node", lambda: fig_reads_per_node(lv_all, outdir, notes)),
            ("hit_rate_vs_cache_size",
             lambda: fig_cache_size(curves, rec, outdir, notes))]
    for name, job in jobs:
        try:
            figures.append((name, job()))
        except Skip as s:
            notes.append("Figure %s not drawn: %s" % (name, s))
        except OSError as e:
            fail("%s: cannot write %s (%s)" % (outdir, name, e.strerror or e))

    # 5.
    md = ["# Sweep analysis of %s" % os.path.basename(path), ""]
    npoints = tot["point"].nunique() if "point" in tot.columns else len(tot)
    md += ["## Design", "",
           "%d design points (distinct `point`), %d total rows, %d rows in "
           "all; rows of unit `%s` analysed." % (npoints, len(tot), len(df), unit),
           ""]
    drows = []
    for c in present:
        levels = sorted_levels(tot[c].astype(str))
        shown = ", ".join(levels) if len(levels) <= 20 else \
            ", ".join(levels[:20]) + ", ... (%d)" % len(levels)
        drows.append([c, str(len(levels)), shown,
                      "yes" if c in factors else
                      ("aliased" if c in varying else "no (one level)")])
    md += [md_table(["factor", "levels", "values", "in the models"], drows), ""]
    md += ["Conventions: hit rates averaged over the factors a figure or "
           "table does not show are plain means over the design points; OsM "
           "reads are averaged geometrically.  The `naive` preset is a level "
           "of the models but is left out of the hit-rate figures and "
           "tables; bypassed and unread levels are left out of the per-level "
           "ones.  Levels are the depths 0..D-1 of the internal nodes; the "
           "leaf level of depth D is D-1.", ""]
    md += ["## Statistics", "",
           "Response rows: unit `%s`, level `total`.  Factors in the models: "
           "%s." % (unit, ", ".join(factors) if factors else "none"), ""]
    md += stat_md
    md += ["## Recommended cache size", "",
           "Per depth, the smallest total cache (cache_bytes of the total rows, "
           "1 kB = %g bytes) whose mean hit rate is within %g percentage points "
           "of the best mean hit rate at that depth: the size at which the hit "
           "rate stops improving.  Naive rows and sizes of 0 are left out."
           % (KB, a.tolerance), ""]
    if rec:
        rows = [[str(r["depth"]), str(r["sizes"]), "%.2f" % (100 * r["best"]),
                 "%.4g" % r["kb"], "%.2f" % (100 * r["hit"]),
                 fmt_num(r["kb_unit"]),
                 ("%g" % THESIS_RECOMMENDED_KB[r["depth"]])
                 if r["depth"] in THESIS_RECOMMENDED_KB else "n/a"]
                for r in rec]
        md += [md_table(["depth", "sizes tried", "best hit rate (%)",
                         "recommended (kB)", "hit rate there (%)",
                         "per unit (kB)", "thesis (kB)"], rows), ""]
        md += ["`recommended` is the cache_bytes of the selected rows (unit "
               "`all`: every unit's caches together); `per unit` divides it "
               "by `units` (n/a when unknown or mixed).  The thesis's sizes "
               "are known here for depths %s only."
               % " and ".join(str(k) for k in sorted(THESIS_RECOMMENDED_KB)), ""]
    else:
        md += ["Not computed (see the notes).", ""]
    md += ["## Hit rate per level", "",
           "Mean hit rate (%%) per level (rows) and depth (columns) over the "
           "non-naive level rows of unit `%s`; bypassed and unread levels "
           "left out.  The leaf level of depth D is level D-1." % unit, ""]
    table, checks = per_level(lv)
    if table:
        md += [table, "",
               "Check of the thesis's finding (levels <= %d near 100%%, leaf "
               "level near 0%%): the upper levels are 0..min(%d, D-2); the "
               "finding holds when the worst of them is >= %g%% and the leaf "
               "level <= %g%%." % (FINDING_TOP_LEVEL, FINDING_TOP_LEVEL,
                                                 FINDING_UPPER_MIN_PCT,
                                                 FINDING_LEAF_MAX_PCT), "",
               md_table(["depth", "upper levels", "worst upper (%)",
                         "leaf level", "leaf (%)", "holds"], checks), ""]
    else:
        md += ["No per-level rows with a cache.", ""]
    md += ["## Figures", "",
           "Each as NAME.png and NAME.svg in this directory.", ""]
    md += ["- `%s`: %s" % (n, d) for n, d in figures]
    md += ["", "## Notes", ""]
    md += ["- " + n for n in notes] if notes else ["- none"]
    md.append("")
    try:
        write_text(os.path.join(outdir, "summary.md"), "\n".join(md))
    except OSError as e:
        fail("%s: cannot write summary.md (%s)" % (outdir, e.strerror or e))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

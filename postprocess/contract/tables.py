"""The columns of the tables derived from the products: the yield-locus tables of ``make loci``
and the tables the figures are drawn from (units, descriptions; the products' own series are in
:mod:`postprocess.contract.schema`).
"""
from __future__ import annotations

from dataclasses import dataclass

# ==========================================================================================
# LOCI table — the yield-locus tables written by ``make loci`` (postprocess.loci)
# ==========================================================================================
# A loci file is *not* a product (no /h5md, no time series): it is a set of column
# tables derived from the triaxial products. HDF5 layout (one 1-d dataset per column,
# all columns of a table of equal length, ``unit`` attribute on every column)::
#
#     /                 attrs: loci_version, kind="loci", criterion, git_commit, date,
#                              command, sources (JSON list of product paths)
#     /loci/runs/<col>      one row per triaxial product        (LOCI_RUNS)
#     /loci/points/<col>    one row per sweep point, seeds averaged   (LOCI_POINTS)
#     /loci/fits/<col>      Mohr–Coulomb fits per packing/model/N/I/compaction_end   (LOCI_FITS)
#     /loci/curvature/<col> power-law fit and curvature test per packing/...  (LOCI_CURVATURE)
#     /loci/trend/<col>     the curvature against ε across packings per model/N/I/rotations/boundary
#                           (LOCI_TREND)
#
# The CSV companions ``<stem>_runs.csv``, ``<stem>_points.csv``, ``<stem>_fits.csv`` have
# the same columns in the same order, SI units (unit in the column name), one header
# line. q is the paper's q = (σ_xx − σ_zz)/2 (tension-positive σ); p = −tr σ/3.

#: 2: compaction_end column (a sweep key) added; 3: preparation, packing_id and rotations keys, peak columns
#: from the shear's control ticks; 5: boundary key (walls | periodic); 6: 95 % intervals (points, fits),
#: fabric_eps0, curvature and trend tables (postprocess.locus_stats); 7: the fixed-strain yield columns;
#: 8: phi_bulk_state (the prepared state's density) in the runs, points and curvature tables, and
#: consolidation (ramp | step) a key of every table
LOCI_VERSION = 8
#: columns added since version 7, with the value a table written before reads: the density NaN
#: (its runs' upstream products may be gone; unknown, not zero), the confinement a step (the
#: ramp came with version 8)
ADDED_SINCE_7 = {"phi_bulk_state": float("nan"), "phi_bulk_state_err": float("nan"), "consolidation": "step"}
LOCI = "/loci"


@dataclass(frozen=True)
class Column:
    """A column of a loci table: name (unit in the name for dimensional ones), unit, type."""

    name: str
    unit: str
    dtype: str  # "f" float, "i" int, "s" string
    description: str


_SWEEP = (
    Column("packing", "1", "s", "packing: aniso | iso | path of a user packing"),
    Column("P_Pa", "Pa", "f", "confining pressure of the triaxial test"),
    Column("model", "1", "s", "contact model: hertz | linear"),
    Column("N", "1", "i", "number of spheres"),
    Column("inertial_number", "1", "f", "target inertial number of the shear stage"),
    Column("compaction_end", "1", "s", "the prepared state (the product its PREPARATION makes): handover (the "
           "load hand-over, the default; the corners aniso-loose and iso-dense) | aniso-dense | iso-loose | "
           "series-r<r> (the fabric series) | dense (frictionless densification) | walls, servo (older "
           "strain-rate compactions) | none (not compressed: PREP=none)"),
    Column("preparation", "1", "s", "what was done to the packing before confinement: "
           "settle+compress | none (tested as it is)"),
    Column("packing_id", "1", "s", "identity of a user's packing: its file's content hash (the run "
           "folder's key); empty for generated packings, whose seeds are averaged"),
    Column("rotations", "1", "s", "the spheres' rotations: free | blocked (a verification aid)"),
    Column("boundary", "1", "s", "the cell's boundary: walls (six rigid walls) | periodic (YADE's periodic cell); "
           "products that do not record one are walled"),
    Column("consolidation", "1", "s", "how the test was confined to P: ramp (the default, a ramp at a controlled "
           "rate) | step; products that do not record one were confined by a step"),
)

LOCI_RUNS = _SWEEP + (
    Column("seed", "1", "i", "packing seed"),
    Column("path", "1", "s", "triaxial product the row comes from"),
    Column("status", "1", "s", "ok | not_reached (partial estimate) | error | duplicate (repeats another run's "
                               "content: counted once) | untested (made outside the tested ranges, "
                               "outside_tested_range: in no fit unless make loci INCLUDE_UNTESTED=1)"),
    Column("criterion", "1", "s", "yield criterion, e.g. plateau:mser"),
    Column("reason", "1", "s", "why not ok (empty if ok)"),
    Column("eps_q_yield", "1", "f", "deviatoric strain at the q_T plateau onset"),
    Column("p_Pa", "Pa", "f", "mean pressure at the onset (window mean)"),
    Column("p_err_Pa", "Pa", "f", "standard error of p_Pa (autocorrelation-aware)"),
    Column("q_Pa", "Pa", "f", "paper's q at the onset (window mean)"),
    Column("q_err_Pa", "Pa", "f", "standard error of q_Pa"),
    Column("qT_plateau_Pa", "Pa", "f", "plateau value of q_T"),
    Column("qT_plateau_err_Pa", "Pa", "f", "standard error of qT_plateau_Pa"),
    Column("g", "1", "f", "statistical inefficiency of q_T on the plateau"),
    Column("peak_source", "1", "s", "ticks (every control tick of the shear) | records (older "
           "products: the smoothed records)"),
    Column("peak_q_over_p", "1", "f", "largest paper's q/p of the shear (NaN if none)"),
    Column("peak_stress_ratio", "1", "f", "largest σ'_zz/σ'_lat of the shear, compression-positive"),
    Column("eps_q_peak", "1", "f", "deviatoric strain at the peak of q/p (NaN if none)"),
    Column("p_peak_Pa", "Pa", "f", "p at the peak of q/p"),
    Column("q_peak_Pa", "Pa", "f", "paper's q at the peak of q/p"),
    Column("sliding_threshold", "1", "f", "fraction of sliding contacts used for the sliding yield"),
    Column("eps_q_sliding", "1", "f", "deviatoric strain where sliding_fraction reaches the threshold"),
    Column("p_sliding_Pa", "Pa", "f", "p there"),
    Column("q_sliding_Pa", "Pa", "f", "paper's q there"),
    Column("eps_q_fixed", "1", "f", "deviatoric strain of the fixed-strain yield measure (window centre; "
           "postprocess.yieldpoint.plateau.strain_yield)"),
    Column("p_fixed_Pa", "Pa", "f", "p at the fixed strain (mean of the records within its window; NaN if "
           "the record ends before it)"),
    Column("q_fixed_Pa", "Pa", "f", "paper's q at the fixed strain"),
    Column("phi_bulk_state", "1", "f", "bulk solid fraction of the prepared state the test starts from (its "
           "compressed product's phi_bulk_final, at the hand-over pressure; NaN if that product is not beside it)"),
    Column("fabric_eps0", "1", "f", "fabric anisotropy ε at the start of the triaxial test (first record; "
           "NaN if not recorded)"),
    # the elastic limit of the product's /summary (postprocess.yieldpoint.elastic; docs/yield.md): NaN for
    # products made before the fine records
    Column("elastic_method", "1", "s", "the elastic limit's criterion, e.g. dissipation:0.0001 (empty if none)"),
    Column("eps_q_elastic", "1", "f", "deviatoric strain at the elastic limit"),
    Column("p_elastic_Pa", "Pa", "f", "p at the elastic limit"),
    Column("p_elastic_err_Pa", "Pa", "f", "its error: p × the rms deviation of p from P over the shear's ticks"),
    Column("q_elastic_Pa", "Pa", "f", "paper's q at the elastic limit"),
    Column("q_elastic_err_Pa", "Pa", "f", "its error: p × the bootstrap standard error of q/p"),
)

LOCI_POINTS = _SWEEP + (
    Column("n_seeds", "1", "i", "number of runs (seeds) with status ok averaged"),
    Column("seeds", "1", "s", "the seeds, ';'-separated"),
    Column("p_Pa", "Pa", "f", "mean over seeds of p at yield"),
    Column("p_err_Pa", "Pa", "f", "error bar: SD/sqrt(n) over seeds, or the single run's SE"),
    Column("q_Pa", "Pa", "f", "mean over seeds of the paper's q at yield"),
    Column("q_err_Pa", "Pa", "f", "error bar of q_Pa (as p_err_Pa)"),
    Column("q_over_p", "1", "f", "q_Pa / p_Pa"),
    Column("q_over_p_err", "1", "f", "error of q_over_p (propagated)"),
    Column("eps_q_yield", "1", "f", "mean deviatoric strain at yield"),
    Column("eps_q_yield_err", "1", "f", "its SD/sqrt(n) (0 for one seed)"),
    Column("peak_q_over_p", "1", "f", "mean over seeds of the peak q/p"),
    Column("peak_q_over_p_err", "1", "f", "its SD/sqrt(n) (0 for one seed: the peak has no within-run error)"),
    Column("peak_stress_ratio", "1", "f", "mean over seeds of the peak σ'_zz/σ'_lat"),
    Column("peak_stress_ratio_err", "1", "f", "its SD/sqrt(n) (0 for one seed)"),
    Column("resid_origin_Pa", "Pa", "f", "q_Pa − M p_Pa of the fit through the origin"),
    Column("resid_intercept_Pa", "Pa", "f", "q_Pa − (M p_Pa + c) of the fit with intercept"),
    Column("ci_source", "1", "s", "seeds (t interval of the seed values, within-run SE as a floor) | "
           "within-run (one seed: the run's SE alone, seed scatter unknown); postprocess.locus_stats"),
    Column("ci_dof", "1", "f", "degrees of freedom of the interval (n_seeds − 1; inf for one seed)"),
    Column("p_ci95_Pa", "Pa", "f", "half-width of the 95 % interval of p_Pa"),
    Column("q_ci95_Pa", "Pa", "f", "half-width of the 95 % interval of q_Pa (the fits' weights)"),
    Column("q_over_p_ci95", "1", "f", "half-width of the 95 % interval of the seed mean of q/p"),
    Column("fabric_eps0", "1", "f", "mean over seeds of ε at the start of the triaxial test"),
    Column("fabric_eps0_err", "1", "f", "its SD/sqrt(n) (0 for one seed)"),
    Column("phi_bulk_state", "1", "f", "mean over seeds of the prepared state's bulk solid fraction"),
    Column("phi_bulk_state_err", "1", "f", "its SD/sqrt(n) (0 for one seed)"),
)

LOCI_FITS = (
    Column("packing", "1", "s", "packing"),
    Column("model", "1", "s", "contact model"),
    Column("N", "1", "i", "number of spheres"),
    Column("inertial_number", "1", "f", "inertial number"),
    Column("compaction_end", "1", "s", "the prepared state: handover | aniso-dense | iso-loose | series-r<r> | dense | "
           "walls | servo | none"),
    Column("preparation", "1", "s", "settle+compress | none"),
    Column("packing_id", "1", "s", "content hash of a user's packing (empty for generated ones)"),
    Column("rotations", "1", "s", "free | blocked"),
    Column("boundary", "1", "s", "walls | periodic"),
    Column("consolidation", "1", "s", "ramp | step"),
    Column("fit", "1", "s", "origin (q = M p) | intercept (q = M p + c)"),
    Column("n_points", "1", "i", "sweep points fitted"),
    Column("M", "1", "f", "slope dq/dp (paper's q)"),
    Column("M_err", "1", "f", "standard error of M"),
    Column("c_Pa", "Pa", "f", "intercept (0 for the origin fit)"),
    Column("c_err_Pa", "Pa", "f", "standard error of c_Pa (0 for the origin fit)"),
    Column("phi_deg", "1", "f", "Mohr–Coulomb friction angle, sin φ = 3M/(3 + M) for the paper's q"),
    Column("rms_resid_Pa", "Pa", "f", "root-mean-square residual"),
    Column("chi2_red", "1", "f", "reduced χ² with the q error bars (NaN if unweighted)"),
    Column("dof", "1", "f", "residual degrees of freedom"),
    Column("M_lo", "1", "f", "lower end of the 95 % interval of M"),
    Column("M_hi", "1", "f", "upper end of the 95 % interval of M"),
    Column("c_lo_Pa", "Pa", "f", "lower end of the 95 % interval of c_Pa (0 for the origin fit)"),
    Column("c_hi_Pa", "Pa", "f", "upper end of the 95 % interval of c_Pa (0 for the origin fit)"),
)

#: keyed as the fits (the columns before ``fit``), one row per packing
LOCI_CURVATURE = LOCI_FITS[:[c.name for c in LOCI_FITS].index("fit")] + (
    Column("fabric_eps0", "1", "f", "the packing's ε at the start of its triaxial tests (mean over points)"),
    Column("phi_bulk_state", "1", "f", "the prepared state's bulk solid fraction (mean over points)"),
    Column("n_points", "1", "i", "sweep points fitted"),
    Column("p_ref_Pa", "Pa", "f", "reference pressure of q = q_ref (p/p_ref)^b: geometric mean of p"),
    Column("q_ref_Pa", "Pa", "f", "q of the power law at p_ref"),
    Column("b", "1", "f", "exponent of the power law (1: Mohr–Coulomb through the origin)"),
    Column("b_err", "1", "f", "standard error of b"),
    Column("b_lo", "1", "f", "lower end of the 95 % interval of b"),
    Column("b_hi", "1", "f", "upper end of the 95 % interval of b"),
    Column("b_pvalue", "1", "f", "two-sided p-value of b = 1 (no curvature)"),
    Column("dof", "1", "f", "residual degrees of freedom"),
    Column("chi2_red", "1", "f", "reduced χ² of the log fit"),
    Column("rms_resid_Pa", "Pa", "f", "root-mean-square of q − q_ref (p/p_ref)^b"),
    Column("n_seed_loci", "1", "i", "seeds whose own locus (3 or more pressures) gave a b"),
    Column("b_seeds", "1", "f", "mean of the per-seed b's (cross-check: a seed's common deviation cancels)"),
    Column("b_seeds_ci95", "1", "f", "half-width of the 95 % t interval of b_seeds (NaN below 2 seeds)"),
    Column("curved", "1", "i", "1 if the curvature is distinguishable from zero at 95 % (b_pvalue < 0.05), "
           "0 if not, -1 if not fitted"),
    Column("verdict", "1", "s", "the test in plain words"),
)

#: keyed as the fits less the packing's own keys: one row per model, N, I, rotations, boundary, consolidation
TREND_KEYS = ("model", "N", "inertial_number", "rotations", "boundary", "consolidation")
LOCI_TREND = tuple(c for c in LOCI_FITS if c.name in TREND_KEYS) + (
    Column("n_packings", "1", "i", "packings with a fitted b and a measured ε"),
    Column("packings", "1", "s", "their packing names, ';'-separated (compaction_end in brackets)"),
    Column("dof", "1", "f", "residual degrees of freedom"),
    Column("b0", "1", "f", "b extrapolated to ε = 0"),
    Column("b0_err", "1", "f", "standard error of b0"),
    Column("slope", "1", "f", "db/dε of the weighted regression of b on ε"),
    Column("slope_err", "1", "f", "standard error of the slope"),
    Column("slope_lo", "1", "f", "lower end of the 95 % interval of the slope"),
    Column("slope_hi", "1", "f", "upper end of the 95 % interval of the slope"),
    Column("slope_pvalue", "1", "f", "two-sided p-value of db/dε = 0"),
    Column("chi2_red", "1", "f", "reduced χ² of the regression"),
    Column("verdict", "1", "s", "the test in plain words"),
)

#: the curvature test under every yield measure a run records (postprocess.loci_measures):
#: keyed as the fits, one row per packing and measure
LOCI_MEASURES = LOCI_FITS[:[c.name for c in LOCI_FITS].index("fit")] + (
    Column("measure", "1", "s", "plateau (q_T plateau onset, the paper's) | peak (peak of the paper's q) | "
           "fixed (q/p at a fixed deviatoric strain)"),
    Column("description", "1", "s", "the measure in words"),
    Column("n_points", "1", "i", "pressures fitted"),
    Column("P_min_Pa", "Pa", "f", "lowest confining pressure fitted"),
    Column("P_max_Pa", "Pa", "f", "highest confining pressure fitted"),
    Column("seeds_min", "1", "i", "fewest seeds of a point"),
    Column("seeds_max", "1", "i", "most seeds of a point"),
    Column("q_over_p_low", "1", "f", "q/p of the point at the lowest pressure (seed means)"),
    Column("q_over_p_high", "1", "f", "q/p of the point at the highest pressure (seed means)"),
    Column("fabric_eps0", "1", "f", "the packing's ε at the start of its triaxial tests"),
    Column("M", "1", "f", "slope of q = M p through the origin"),
    Column("M_lo", "1", "f", "lower end of the 95 % interval of M"),
    Column("M_hi", "1", "f", "upper end of the 95 % interval of M"),
    Column("b", "1", "f", "exponent of q = q_ref (p/p_ref)^b (1: Mohr–Coulomb through the origin)"),
    Column("b_lo", "1", "f", "lower end of the 95 % interval of b"),
    Column("b_hi", "1", "f", "upper end of the 95 % interval of b"),
    Column("b_pvalue", "1", "f", "two-sided p-value of b = 1"),
    Column("n_seed_loci", "1", "i", "seeds whose own locus gave a b"),
    Column("b_seeds", "1", "f", "mean of the per-seed b's"),
    Column("b_seeds_ci95", "1", "f", "half-width of the 95 % t interval of b_seeds (NaN below 2 seeds)"),
    Column("curved", "1", "i", "1 if b = 1 is rejected at 95 %, 0 if not, -1 if not fitted"),
    Column("verdict", "1", "s", "the test in plain words"),
)

#: the curvature against ε over the seeds' own loci, per measure (postprocess.loci_measures.seed_trend)
_NT = len(TREND_KEYS)
LOCI_MEASURES_TREND = LOCI_TREND[:3] + (
    Column("compaction_end", "1", "s", "the preparation whose seeds are regressed (handover | dense | ...)"),
) + LOCI_TREND[3:_NT] + (
    Column("packings", "1", "s", "the packings whose seeds are regressed, ';'-separated (one: at one density)"),
    Column("measure", "1", "s", "plateau | peak | fixed (LOCI_MEASURES)"),
    Column("P_min_Pa", "Pa", "f", "lowest confining pressure fitted"),
    Column("n_seed_loci", "1", "i", "seed loci with a fitted b and a measured ε"),
    Column("seed_loci", "1", "s", "their packing:seed names, ';'-separated"),
    Column("eps_min", "1", "f", "smallest seed ε"),
    Column("eps_max", "1", "f", "largest seed ε"),
) + LOCI_TREND[_NT + 2:]

#: the paper's claim as a test, and the other effects between two corner states, per measure: the
#: curvature of one state's locus against another's at one model, N, I (postprocess.loci_measures.claim)
LOCI_CLAIM = LOCI_TREND[:_NT] + (
    Column("comparison", "1", "s", "claim (the paper's: aniso-dense against iso-dense) | density-aniso | "
                                   "density-iso | fabric-loose (postprocess.loci_measures.COMPARISONS) | law | size "
                                   "(one dense state at another model or N against Hertz–Mindlin, N = 2000; "
                                   "the row's model and N are state a's)"),
    Column("measure", "1", "s", "elastic (the default: the paper's elastic limit) | plateau | peak | fixed"),
    Column("P_min_Pa", "Pa", "f", "lowest confining pressure fitted"),
    Column("state_a", "1", "s", "the state whose b is b_a, by its PREPARATION= name (aniso-dense)"),
    Column("state_b", "1", "s", "the state it is set against (iso-dense)"),
    Column("fabric_eps_a", "1", "f", "ε of state a at the start of its tests (mean over points)"),
    Column("fabric_eps_b", "1", "f", "ε of state b"),
    Column("phi_bulk_a", "1", "f", "bulk solid fraction of state a (mean over points)"),
    Column("phi_bulk_b", "1", "f", "bulk solid fraction of state b"),
    Column("n_points_a", "1", "i", "pressures of state a's locus"),
    Column("n_points_b", "1", "i", "pressures of state b's locus"),
    Column("b_a", "1", "f", "exponent of state a's locus q = q_ref (p/p_ref)^b"),
    Column("b_b", "1", "f", "exponent of state b's locus"),
    Column("delta_b", "1", "f", "b_a − b_b (the paper's claim: < 0, the anisotropic locus bends more)"),
    Column("delta_b_err", "1", "f", "its standard error √(σ_a² + σ_b²)"),
    Column("dof", "1", "f", "Welch–Satterthwaite degrees of freedom (inf: both error bars known)"),
    Column("delta_b_lo", "1", "f", "lower end of the 95 % interval of delta_b"),
    Column("delta_b_hi", "1", "f", "upper end of the 95 % interval of delta_b"),
    Column("pvalue", "1", "f", "two-sided p-value of delta_b = 0"),
    Column("verdict", "1", "s", "the test in plain words"),
)

LOCI_TABLES = {"runs": LOCI_RUNS, "points": LOCI_POINTS, "fits": LOCI_FITS, "curvature": LOCI_CURVATURE,
               "trend": LOCI_TREND}


# ==========================================================================================
# FIGURE tables — the small CSV tables the paper's figures are drawn from (docs/figures)
# ==========================================================================================
# Written from the runs by ``make loci`` (``python -m postprocess.figures.all --write-tables``),
# read by ``make figures``, which then needs no run. One header line, the columns in this
# order, SI (unit in the column name); q is the paper's q = (σ_xx − σ_zz)/2, p = −tr σ/3.

#: Figs. 5–7: the stress partition of every run drawn, one row per record
PARTITION_CURVES = tuple(c for c in _SWEEP if c.name in ("packing", "P_Pa", "model", "N", "compaction_end")) + (
    Column("seed", "1", "i", "packing seed"),
    Column("eps_q", "1", "f", "deviatoric strain of the record"),
    Column("q_over_p", "1", "f", "paper's q over p"),
    Column("qN_over_p", "1", "f", "normal-force part q_N of q, over p"),
    Column("qT_over_p", "1", "f", "tangential-force part q_T of q, over p"),
    Column("onset_eps_q", "1", "f", "ε_q of the run's q_T plateau onset (postprocess.yieldpoint.plateau; NaN if none), "
           "the same on every row of a run"),
)

#: the loci points' columns the DEM-vs-EMT table repeats (the DEM's side), in its order
DEM_VS_EMT_FROM_POINTS = ("P_Pa", "n_seeds", "ci_source", "p_Pa", "p_ci95_Pa", "q_Pa", "q_ci95_Pa", "q_over_p",
                          "q_over_p_ci95", "fabric_eps0", "fabric_eps0_err")
#: the EMT at each locus point's measured state beside the DEM's q/p (postprocess.dem_vs_emt), keyed as
#: the fits, then the point's pressure
DEM_VS_EMT = LOCI_FITS[:[c.name for c in LOCI_FITS].index("fit")] + tuple(
    next(c for c in LOCI_POINTS if c.name == n) for n in DEM_VS_EMT_FROM_POINTS) + (
    Column("coordination0", "1", "f", "measured coordination number k there (first record of coordination), seed mean"),
    Column("solid_fraction0", "1", "f", "measured solid fraction φ there (first record of solid_fraction), seed mean"),
    Column("eps_settled", "1", "f", "ε of the settled heap before compression (last record of settled.h5's "
           "fabric_eps beside the runs; NaN if none)"),
    Column("emt_omega", "1", "f", "EMT first-yield q/p ω(ε) of the elastic consolidated state (Eq. 19) at fabric_eps0"),
    Column("emt_q_over_p", "1", "f", "EMT first-yield q/p at p_Pa with the model's own p₁ (ω, or χ where "
           "consolidation slides: |ε| beyond the sliding thresholds)"),
    Column("emt_bent", "1", "i", "1 if the model's own consolidation slides at p_Pa (χ applies), else 0"),
    Column("p1_imposed_Pa", "Pa", "f", "first-sliding pressure imposed for emt_chi_imposed (the reading of "
           "the paper's Figs. 1–3)"),
    Column("emt_chi_imposed", "1", "f", "EMT first-yield q/p with p₁ imposed: χ(p/p₁) (Eq. 25) for p_Pa > p₁, "
           "ω below; Eq. (6) then holds at p₁ only at ε = ε*"),
    Column("emt_omega_settled", "1", "f", "ω at eps_settled (NaN without a settled product)"),
    Column("eps_paper", "1", "f", "the paper's Table I ε of the packing (NaN for a packing it does not have)"),
    Column("emt_omega_paper", "1", "f", "ω at eps_paper"),
    Column("eps_match", "1", "f", "the ε at which the EMT's ω equals the DEM's q/p (NaN outside ω's range)"),
    Column("eps_match_lo", "1", "f", "eps_match of q/p − q_over_p_ci95"),
    Column("eps_match_hi", "1", "f", "eps_match of q/p + q_over_p_ci95"),
)

#: the sliding figure (postprocess.mobilisation, figures/fig_sliding.py): one row per record of a
#: confinement path, per confined state (the shear's first record), and the EMT's prediction per packing
SLIDING_TABLE = (
    Column("source", "1", "s", "confinement (a record of the confinement path) | confined (the shear's first "
           "record: the end of the confinement) | emt (the EMT's affine consolidation at the packing's mean ε)"),
    Column("packing", "1", "s", "packing: aniso | iso"),
    Column("seed", "1", "i", "packing seed (-1 for emt)"),
    Column("P_Pa", "Pa", "f", "pressure the product was confined to (NaN for emt)"),
    Column("confine_ramp_steps", "1", "i", "steps of the product's ramp of the confining goal (0: a step to P, "
           "and every product made before the ramp existed; -1 for emt)"),
    Column("step", "1", "i", "YADE step of the record (-1 for emt)"),
    Column("p_Pa", "Pa", "f", "mean pressure of the record, −tr σ/3 of the wall stress (NaN for emt: the same at every p)"),
    Column("sliding_fraction", "1", "f", "fraction of loaded particle contacts with |f_t| ≥ (1 − 1e-6) μ f_n"),
    Column("mobilisation_mean", "1", "f", "mean of m = |f_t|/(μ f_n) over loaded particle contacts (NaN where not "
           "recorded: confined rows)"),
    Column("mobilisation_above_090", "1", "f", "fraction of loaded particle contacts with m ≥ 0.9"),
    Column("mobilisation_above_099", "1", "f", "fraction of loaded particle contacts with m ≥ 0.99"),
    Column("solid_fraction", "1", "f", "φ_box of the record"),
    Column("coordination", "1", "f", "2 × particle contacts / particles"),
    Column("fabric_eps", "1", "f", "fabric anisotropy ε of the particle contacts (emt: the ε it was evaluated at)"),
    Column("strain_v", "1", "f", "volumetric strain −tr ln(L/L0) since the compressed state, compaction-positive "
           "(NaN where not recorded)"),
)

#: the table of prepared states (``make states`` → docs/figures/states.csv, yade_scripts/orchestration/states.py):
#: one row per compressed product of a named preparation, its last record and /summary
STATES_TABLE = (
    Column("preparation", "1", "s", "the named preparation (PREPARATION=; yade_scripts/core/preparations.py)"),
    Column("packing", "1", "s", "the packing it starts from: aniso | iso"),
    Column("model", "1", "s", "contact model: hertz | linear"),
    Column("N", "1", "i", "number of spheres"),
    Column("seed", "1", "i", "packing seed"),
    Column("phi_box", "1", "f", "solid volume / box volume of the compressed state (/summary phi_reached)"),
    Column("phi_bulk", "1", "f", "bulk solid fraction, 2 D from every wall (/summary phi_bulk_final)"),
    Column("Z", "1", "f", "2 × particle contacts / particles (/summary coordination_final)"),
    Column("Z_nonrattler", "1", "f", "coordination without rattlers (/summary coordination_nonrattler_final)"),
    Column("fabric_eps", "1", "f", "fabric anisotropy ε = (15/4)(A_zz − 1/3) (/summary fabric_eps_final)"),
    Column("sliding_fraction", "1", "f", "fraction of contacts at the Coulomb limit, the last record"),
    Column("p_Pa", "Pa", "f", "mean wall stress of the compressed state (/summary p_final)"),
    Column("settle_steps", "1", "i", "steps of the settling (0: the isotropic cube has none)"),
    Column("compress_steps", "1", "i", "steps of the compression (/summary steps)"),
    Column("compress_wall_s", "s", "f", "wall time of the compression's phases (/summary <phase>_seconds; the "
           "machine's load included)"),
    Column("product", "1", "s", "the compressed product"),
    Column("command", "1", "s", "the command that makes it"),
)

#: the loci runs' columns that key a row of ELASTIC_ERROR (the shear's inertial number last)
#: the elastic-limit loci's sensitivity to the irreversibility level W* (postprocess.elastic_level,
#: docs/loci.md): one row per level and state (b) or comparison (Δb, as LOCI_CLAIM)
ELASTIC_LEVEL = (
    Column("level", "1", "f", "the level W* the excess frictional dissipation over p V reaches (default 1e-4)"),
    Column("row", "1", "s", "state (a locus's b) | a LOCI_CLAIM comparison (claim, density-aniso, ...) | "
                            "fabric-series (db/dε)"),
    Column("name", "1", "s", "the state's PREPARATION= name, or state_a − state_b"),
) + tuple(next(c for c in _SWEEP if c.name == k) for k in ("model", "N")) + (
    Column("n_points", "1", "i", "pressures of the locus (of state a for a comparison; seed loci for fabric-series)"),
    Column("b", "1", "f", "exponent of q = q_ref (p/p_ref)^b, or Δb = b_a − b_b, or the slope db/dε"),
    Column("b_lo", "1", "f", "lower end of its 95 % interval"),
    Column("b_hi", "1", "f", "upper end of its 95 % interval"),
    Column("pvalue", "1", "f", "p-value of b = 1, or of Δb = 0, or of db/dε = 0"),
)
#: the runs behind ELASTIC_LEVEL: one LOCI_RUNS row per level and run, its elastic columns measured
#: at that level (what a rebuild without the product carries, postprocess/carried.py)
ELASTIC_LEVEL_RUNS = ELASTIC_LEVEL[:1] + LOCI_RUNS

ELASTIC_ERROR_KEYS = ("packing", "N", "model", "compaction_end", "P_Pa", "inertial_number")
#: the elastic limit's error bar and rate convergence (postprocess.elastic_error, docs/yield.md, "Error
#: and rate"): one row per ELASTIC_ERROR_KEYS of the runs given, seeds pooled
ELASTIC_ERROR = tuple(next(c for c in _SWEEP if c.name == k) for k in ELASTIC_ERROR_KEYS) + (
    Column("n_seeds", "1", "i", "runs (seeds) with an elastic limit"),
    Column("seeds", "1", "s", "their seeds, space-separated"),
    Column("q_over_p", "1", "f", "seed mean of the elastic limit's q/p"),
    Column("q_over_p_sd", "1", "f", "seed-to-seed standard deviation of it (n − 1)"),
    Column("q_over_p_se", "1", "f", "standard error of the seed mean: SD/√n"),
    Column("rel_se_run_median", "1", "f", "median over the runs of a run's own relative standard error "
           "(the bootstrap over its record noise, docs/yield.md)"),
    Column("rel_se_run_max", "1", "f", "largest relative standard error of one run"),
    Column("eps_q", "1", "f", "seed mean of the deviatoric strain at the elastic limit"),
    Column("rate_change", "1", "f", "relative change of the seed mean from the next larger I of the same other keys: "
           "mean over the shared seeds of q/p(I)/q/p(I_larger) − 1 (NaN for "
           "the largest I)"),
    Column("rate_change_se", "1", "f", "its standard error over the shared seeds (NaN with fewer than 2)"),
)

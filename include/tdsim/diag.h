/* diag_: which physical effect is missing — a case's measurements against every candidate
 * (the effects of the library and the registered PARAM_FIT constants), screened, fitted,
 * tested and ranked, with honest verdicts.
 *
 * Candidates.  An effect of the library (model effects, effect.h, and measurement effects,
 * fxlib.h): its switch ([effects] NAME = on) and its fit parameters (effect_fit: the value at
 * which it does nothing, its bounds), starting at the off values; "the effect is missing".  A
 * PARAM_FIT key of the model (per cylinder key_cylN for a per-cylinder key of an engine of
 * several cylinders): "this constant is wrong", two-sided, bounds 0.6 .. 1.6 x the case's value
 * within the registry's range (a key set to auto, or 0, is left out).  Keys of [calibrate]
 * params are not candidates (with refit they are the base).  On an engine of several
 * cylinders an effect of one cylinder (an INT key "cylinder": injector_fault) is a candidate
 * per cylinder, NAME_cylK, and an effect with a per-cylinder fit key (blowby's area) is one for
 * the engine (every cylinder alike) and one per cylinder, NAME_cylK (the others at off).
 *
 * Measurements: every one of the case with its own weight (the fits ignore a [calibrate]
 * measurements selection, so that the fits' chi^2 and the screening's are the same sum).
 *
 * Base.  Without refit the case as it is; with refit the case's [calibrate] params fitted first
 * (calfit_), so that an effect is not judged against a mis-calibrated base; every candidate is
 * then fitted jointly with them.
 *
 * Screening (a score test, Rao 1948): at the base point, the weighted residuals r (chi^2 =
 * r.r) and, by forward differences of 1 % of each parameter's range (into its admissible side
 * for a one-sided parameter), the columns J_c of every candidate parameter and J_b of the base
 * parameters; with r and J_c projected orthogonally to J_b, the score is the chi^2 drop of the
 * linearised fit, r' J (J'J)^-1 J' r, over the candidate's parameters that move into their
 * admissible side (an active set).  One evaluation per parameter: about one Jacobian.
 *
 * Fits.  The top candidates by score (top), each with NLopt over its parameters (and the base
 * parameters under refit) from the base point with the effect at off (calfit_).
 *
 * Fresh evaluations.  A fit's own chi^2 comes from its chain of warm starts (each run from the
 * best point's state so far); the steady state found depends on its start by the search's
 * tolerance, and the lowest of a fit's evaluations is biased low by that noise.  The test's
 * numbers are therefore from runs that start alike, every job from the base point's state:
 * each fitted point and, with refit, the null at its base values are run again so.
 *
 * Test.  The likelihood ratio Delta chi^2 = chi^2_null - chi^2_after (the sigmas known: the
 * log-likelihood ratio times 2), chi^2_null the lowest of the base fit's and, with refit, of the
 * chi^2 at each candidate fit's base values with the candidate off (one evaluation each: a base
 * fit that stopped short of its optimum would otherwise credit every candidate with the rest).  Its null distribution is chi^2_p for p parameters inside
 * their bounds; a parameter whose off value is its bound (a one-sided effect, e.g. a leak area
 * >= 0) makes it the chi-bar-square mixture sum_i C(q, i) 2^-q chi^2_{p-q+i} for q such
 * parameters (Self & Liang 1987; for one parameter the 50:50 mixture of 0 and chi^2_1, Chernoff
 * 1954).  The p-value is corrected for testing every screened candidate by Bonferroni's bound
 * (Dunn 1961): p = min(1, M p_raw) over the M candidates screened, so that on data without a
 * missing effect the probability of any false alarm is at most the level.
 * A candidate is "significant" when its corrected p-value is below the level AND its fit
 * leaves residuals that are noise-like: chi^2/dof at most the 99.9 % point of chi^2_dof / dof
 * (1 + 3.09 sqrt(2/dof)); a candidate below the level whose fit leaves more is "partial" (it
 * explains a part of a misfit that nothing in the library explains: its test is then made with
 * Delta chi^2 / s^2, s^2 = chi^2/dof of the best fit, like an F test); else "not significant".
 * Ranking: the fitted candidates by Delta AIC = 2 p - Delta chi^2 (Akaike 1974; Delta BIC =
 * p ln m - Delta chi^2, Schwarz 1978, is reported too), then the others by score.
 * Not distinguishable: the first two significant candidates whose Delta AIC differ by less than
 * 2 (Burnham & Anderson 2002: "substantial support" for both); the probes (a motored run at the
 * case's point, the case at 0.75 and 1.25 x its speed) are run with both fitted candidates and
 * the one whose predictions differ most in sigma units (the root of the sum of squared
 * differences over sigma in one window) is named.
 * Signature (when nothing is significant but the base is not noise-like): where the error sits
 * (the entries' chi^2 shares by window, channel, measurement, cylinder; the closed part of the
 * cycle or the gas exchange) and what it grows with (the correlation of the residual / sigma
 * with the measured pressure of a trace; for each channel of points that carries >= 10 % of
 * the error, of its residuals row by row with the inputs and measured speed, load, pressure,
 * temperature and mass flow of the rows, named when Fisher's z gives p < 0.01), in words.
 *
 * Library code: nothing printed.  Determinism: the same for the same case and thread count.
 */
#ifndef TDSIM_DIAG_H
#define TDSIM_DIAG_H

#include <stddef.h>
#include "tdsim/calfit.h"
#include "tdsim/cmp.h"
#include "tdsim/error.h"
#include "tdsim/model.h"

struct cfg;

#define DIAG_MAX_CAND 160
#define DIAG_MAX_P 4            /* parameters of one candidate */
#define DIAG_MAX_SET 2          /* fixed overrides of one candidate (its switch, ...) */
#define DIAG_NAME 96
#define DIAG_TEXT 1024

typedef enum { DIAG_EFFECT = 0, DIAG_MEAS_EFFECT = 1, DIAG_PARAM = 2 } diag_kind;
enum { DIAG_CAND_EFFECTS = 1, DIAG_CAND_PARAMS = 2, DIAG_CAND_ALL = 3 };
typedef enum {
    DIAG_SCREENED = 0,          /* not fitted */
    DIAG_NOT_SIGNIFICANT = 1,
    DIAG_PARTIAL = 2,
    DIAG_SIGNIFICANT = 3,
    DIAG_NOT_APPLICABLE = 4     /* its evaluation failed (e.g. a manifold leak on plenums) */
} diag_verdict;

typedef struct diag_options {
    int jobs;                   /* threads (<= 0: every processor) */
    int refit;                  /* fit the case's [calibrate] params first and with each */
    int candidates;             /* DIAG_CAND_ bits */
    const char *effects;        /* only these effects (blank/comma list; NULL: all) */
    const char *exclude;        /* leave out these effects or keys */
    const char *measurements;   /* only these, NAME[:WEIGHT] ... (NULL or "all": every one) */
    int top;                    /* candidates fitted (<= 0: 3) */
    double level;               /* of the test (<= 0: 0.05) */
    const volatile int *interrupt;
    void (*progress)(void *ctx, const char *stage, int done, int total);
    void *progress_ctx;
} diag_options;

typedef struct diag_candidate {
    char name[DIAG_NAME];       /* "blowby", "combustion.k1" */
    int kind;                   /* diag_kind */
    int np;
    char key[DIAG_MAX_P][DIAG_NAME];
    double off[DIAG_MAX_P], lower[DIAG_MAX_P], upper[DIAG_MAX_P];
    int one_sided[DIAG_MAX_P];  /* its off value is a bound */
    char set[DIAG_MAX_SET][DIAG_NAME]; /* "effects.blowby=on", "blowby.area_mm2=0" ... */
    int nset;
    double score;               /* screening: linearised chi^2 drop */
    int fitted;
    double chi2_after;          /* NaN: not fitted */
    double x[DIAG_MAX_P];       /* fitted values */
    int dof;
    double delta_chi2, delta_aic, delta_bic, p_raw, p_value, explained_pct;
    int verdict;                /* diag_verdict */
    char improved[DIAG_TEXT];   /* where it improved, in words */
    calfit *fit;                /* its fit (owned) */
    cmp_result after;           /* the comparison at its fit (top three) */
    int have_after;
} diag_candidate;

typedef struct diag_result {
    size_t m;                   /* residuals with a sigma */
    int nbase;                  /* base parameters (refit) */
    char base_key[CALIB_MAX_PARAMS][CALIB_NAME_MAX];
    double base_x[CALIB_MAX_PARAMS];
    double chi2_case;           /* the case as it is */
    double chi2_base;           /* after the base refit (= chi2_case without) */
    double chi2_null;           /* the null's: the lowest of chi2_base and the chi^2 at each
                                   fit's base values with its candidate off (refit) */
    int dof_base;
    cmp_result before;          /* the comparison at the base point */
    int ncand;
    diag_candidate *cand;       /* ncand, in rank order */
    int screened;               /* M of the correction */
    double level;
    double noise_limit;         /* the chi^2/dof a noise-like fit stays below (best's dof) */
    int noise_like_base;
    int noise_like_best;
    int indistinct;             /* the first two are not distinguishable */
    char verdict[DIAG_TEXT];
    char separate[DIAG_TEXT];   /* the probe that separates them ("" none) */
    char signature[DIAG_TEXT];
    double time_screen, time_fits, time_total;
    int evaluations;
} diag_result;

/* Diagnose case cc (loaded; origins for messages) on the model handle m (built from it). */
td_status diag_run(const calfit_case *cc, const struct cfg *origins, const model *m,
                   const diag_options *o, diag_result *r, td_error *err);

void diag_result_free(diag_result *r);

/* "effect", "measurement effect", "parameter" */
const char *diag_kind_name(int kind);
/* "significant", "partial", "not significant", "screened", "not applicable" */
const char *diag_verdict_name(int v);

/* P(X > x) for X ~ chi^2_k (k >= 1; x >= 0). */
double diag_chi2_sf(double x, int k);

/* The likelihood-ratio p-value of Delta chi^2 = x for p parameters of which q are one-sided
 * at their off value: sum_i C(q, i) 2^-q P(chi^2_{p-q+i} > x) (chi^2_0: 0 for x > 0). */
double diag_lr_pvalue(double x, int p, int q);

/* Write diagnosis.csv, with_<candidate>.ini for the fitted candidates that improved the fit,
 * before/ and with_<candidate>/ comparisons of the top three and report.html into dir (made);
 * case_path: the case file the .ini files include. */
td_status diag_write(const diag_result *r, const char *dir, const char *case_path,
                     const char *title, int plots, td_error *err);

#endif

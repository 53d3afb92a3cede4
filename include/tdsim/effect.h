/* effect_: the mechanism of the effect library — physics the default model leaves out, each in
 * one file, switched on by one key, fittable, and free when off.
 *
 * An effect is described once, in its own file, by an effect_desc: its name (the key of
 * [effects] that switches it, `[effects] blowby = on`, and the section [NAME] of its
 * parameters), one line of physics and its source, its kind (a model effect changes the
 * engine's equations; a measurement effect changes how a measured trace is read), its
 * parameters (a param_section like any module's, so that case files, --set, sweeps and
 * calibration reach them by name), for each parameter a fit may move the value at which the
 * effect does nothing ("off") and bounds, the channels and windows it should move (its
 * signature, for a diagnosis to describe and test), its states and its hooks.
 *
 * Lists.  An effect_list registers effects; position i of a list is slot i of the parameter
 * block's effect_store.  The model effects are effect_model_list's (one line each in
 * effect.c); the measurement effects are the comparison's (fxlib.h).  A caller may add an
 * effect of its own with effect_list_add and bind it (effect_list_bind) like the shipped ones.
 *
 * Storage.  A parameter block holds an effect_store: a switch and a parameter slot of
 * EFFECT_PARAM_BYTES (aligned for any member) per effect.  effect_list_bind places each
 * effect's switch as one part of the section [effects] (param.h: a section in parts) and its
 * [NAME] section at its slot.
 *
 * Free when off.  engine_init keeps the effects switched on in an effect_set (effect_set_build)
 * and allocates their states in the state vector only then.  With none on the layout, the
 * right-hand side and the events are the model's without effects, bit for bit: each stage
 * tests for an empty set once.
 *
 * States.  An effect may have states per cylinder and engine-level states; each is dynamic
 * (integrated), held (changed only by the effect's event hooks, with a zero rate: data of the
 * cycle that the steady-state search then sees as states) or a quadrature (a running integral
 * for its balances).  In the state vector an effect's block is its per-cylinder states for
 * cylinder 1, 2, ..., then its engine-level ones; the blocks follow the cylinders' (engine.h).
 *
 * Hooks of a model effect (any may be NULL), each a call at a stage with that stage's data:
 *   setup        engine_init: check that it applies, precompute into effect_run.data;
 *   initial      a cylinder's first-guess state: the effect's states of that cylinder;
 *   port         before the valve flows: the gas arriving at the intake valve (port heating);
 *   flows        after the valve flows: the chambers' mass and energy fluxes (blow-by, a
 *                crevice, a fuel admitted with the air);
 *   gate         a factor on the Whitehouse-Way reaction of the chamber the fuel is injected
 *                into (an ignition delay);
 *   combustion   after the combustion (a second fuel burning);
 *   heat         after the heat loss (more heat transfer);
 *   cycle_start  at the cylinder's injection decision (a new cycle): reset per-cycle states;
 *   event        at the effect's own local angle in every cylinder (event_local, e.g. IVC);
 *   injection    when a cylinder's injection is decided (an injector fault);
 *   airpath      after the cylinders, before the air path's rates: the volumes' fluxes (a
 *                manifold leak);
 *   non_air      unburned gas in a cylinder that is not air (a fuel admitted with the air), so
 *                that the trapped air is the air.
 * A measurement effect has one hook, trace: how one trace measurement is processed.
 * Invariant: effect_desc, effect_list and a built effect_set are read-only while the engine
 * runs; hooks write only the stage data and state rates they are given.
 */
#ifndef TDSIM_EFFECT_H
#define TDSIM_EFFECT_H

#include <stddef.h>
#include "tdsim/airpath.h"
#include "tdsim/cyl.h"
#include "tdsim/error.h"
#include "tdsim/inj.h"
#include "tdsim/param.h"
#include "tdsim/thermo.h"
#include "tdsim/vol.h"

#define EFFECT_MAX 16           /* effects in one list (one layer's) */
/* an effect's parameter struct fits in its slot: numbers and two text values (a name and a
 * file, PARAM_STR_MAX each: fumigated_fuel's fuel by name from a table) */
#define EFFECT_PARAM_BYTES (2 * PARAM_STR_MAX + 512)
#define EFFECT_DATA_MAX 48      /* doubles an effect's setup may keep per engine */
#define EFFECT_STATES_MAX 8     /* states of an effect per cylinder, and engine-level */

typedef enum { EFFECT_MODEL = 0, EFFECT_MEASUREMENT = 1 } effect_kind;

/* A parameter a fit may move: its key in [NAME] and, in its user unit, the value at which the
 * effect does nothing and the bounds of a fit (within the key's valid range). */
typedef struct effect_fit {
    const char *key;
    double off;
    double lower, upper;
} effect_fit;

typedef enum { EFFECT_LOWERS = -1, EFFECT_MOVES = 0, EFFECT_RAISES = 1 } effect_direction;

/* A channel and window an effect should move as its fit parameters leave their off values:
 * channel "p_bar" of a trace (windows as the comparison names them: compression, combustion,
 * expansion, gas_exchange) or a column of cycles.csv / summary.csv (window "points" or
 * "cycles"); "_cylK" ends the name of a column of the effect's own cylinder. */
typedef struct effect_sig {
    const char *channel;
    const char *window;
    int direction;     /* effect_direction */
    const char *note;  /* when and how much, in words */
} effect_sig;

typedef enum {
    EFFECT_STATE_DYNAMIC = 0,
    EFFECT_STATE_HELD = 1,
    EFFECT_STATE_QUADRATURE = 2
} effect_state_kind;

typedef struct effect_state {
    const char *name;  /* cyl3.crevice.m, boost_leak.m_lost */
    int kind;          /* effect_state_kind */
    double scale;      /* typical magnitude, SI (tolerances, scaling) */
    int nonneg;        /* the sanitiser keeps it >= 0 */
} effect_state;

struct effect_desc;
struct td_params;
struct ptrace_params;

/* An effect switched on in an engine. */
typedef struct effect_run {
    const struct effect_desc *d;
    const void *par;        /* its parameters (SI) in the engine's td_params */
    int iy;                 /* its first state in the engine's state vector (-1: none) */
    int n_cyl;
    double event_local;     /* local angle of its event in every cylinder, rad (NaN: none) */
    double data[EFFECT_DATA_MAX]; /* what its setup computed */
} effect_run;

/* What an effect's setup sees of the engine being built. */
typedef struct effect_env {
    const struct td_params *P;
    const thermo_db *db;
    const cyl_model *cyl;   /* n_cyl cylinder models */
    int n_cyl;
    int turbocharged;       /* the air path has manifolds (else fixed plenums) */
} effect_env;

/* What a cylinder hook sees: the evaluation and its stage data. */
typedef struct effect_cyl {
    int k;                  /* cylinder, 0-based */
    const cyl_model *c;
    const thermo_db *db;
    double theta, phi, omega; /* local and global angle, rad; crank speed, rad/s */
    const double *y;        /* the cylinder's block */
    const cyl_inputs *in;
    const cyl_out *out;     /* kinematics, V_mc and dV/dt of this evaluation */
    cyl_stage *v;           /* the stage's data: read, and add to */
    const vol_gas *gi;      /* the intake manifold's gas */
    const double *s;        /* this effect's states of this cylinder */
    double *ds;             /* their time derivatives */
} effect_cyl;

/* What an event hook (initial, cycle_start, event) sees. */
typedef struct effect_event {
    int k;
    const cyl_model *c;
    const thermo_db *db;
    double theta;           /* local angle, rad */
    const double *y;        /* the cylinder's block */
    double Tw;              /* its main-chamber wall temperature, K */
    double *s;              /* this effect's states of this cylinder (may be changed) */
} effect_event;

/* What the air-path hook sees. */
typedef struct effect_air {
    const airpath *ap;
    airpath_ws *ws;         /* the volumes' gases and the fluxes into them */
    const double *s;        /* this effect's engine-level states */
    double *ds;             /* their time derivatives */
} effect_air;

typedef struct effect_desc {
    const char *name;       /* [effects] NAME = on; its parameters in [NAME] */
    const char *physics;    /* one line */
    const char *source;     /* authors, year, equation */
    int kind;               /* effect_kind */
    const param_section *section; /* [NAME] (its name is the effect's) */
    size_t params_size;     /* sizeof its parameter struct (<= EFFECT_PARAM_BYTES) */
    param_desc sw;          /* the switch, and the part of [effects] it is (EFFECT_SWITCH) */
    param_section sw_section;
    const effect_fit *fit;
    int nfit;
    const effect_sig *sig;
    int nsig;
    const effect_state *cyl_states; /* per cylinder */
    int ncyl_states;
    const effect_state *eng_states; /* engine-level */
    int neng_states;
    /* model hooks */
    td_status (*setup)(effect_run *r, const effect_env *env, td_error *err);
    void (*initial)(const effect_run *r, effect_event *e);
    const vol_gas *(*port)(const effect_run *r, const effect_cyl *e, vol_gas *buf);
    void (*flows)(const effect_run *r, effect_cyl *e);
    double (*gate)(const effect_run *r, effect_cyl *e);
    void (*combustion)(const effect_run *r, effect_cyl *e);
    void (*heat)(const effect_run *r, effect_cyl *e);
    void (*cycle_start)(const effect_run *r, effect_event *e);
    void (*event)(const effect_run *r, effect_event *e);
    void (*injection)(const effect_run *r, int k, inj_event *e);
    void (*airpath)(const effect_run *r, effect_air *e);
    double (*non_air)(const effect_run *r, const double *s);
    /* measurement hook: change the processing pp of trace measurement `measurement` */
    void (*trace)(const void *par, const char *measurement, struct ptrace_params *pp);
} effect_desc;

/* The switch of effect variable SELF named NAME (a string literal), in its designated
 * initializer: `EFFECT_SWITCH(fx_blowby, "blowby", "leakage past the rings")`. */
#define EFFECT_SWITCH(SELF, NAME, DOC)                                                             \
    .name = NAME,                                                                                  \
    .sw = {.key = NAME, .type = PARAM_BOOL, .unit = "-", .def = 0, .offset = 0, .doc = DOC},        \
    .sw_section = {.name = "effects",                                                              \
                   .doc = "effects the default model leaves out, switched on (tdsim effects)",    \
                   .params = &(SELF).sw,                                                           \
                   .n = 1}

/* The parameter storage of a block: switch and slot i for effect i of its list. */
typedef union effect_slot {
    max_align_t align;
    unsigned char bytes[EFFECT_PARAM_BYTES];
} effect_slot;

typedef struct effect_store {
    int on[EFFECT_MAX];
    effect_slot slot[EFFECT_MAX];
} effect_store;

typedef struct effect_list {
    const effect_desc *fx[EFFECT_MAX];
    int n;
} effect_list;

/* The shipped model effects, in the order of their slots. */
void effect_model_list(effect_list *l);

/* Check a description: a name that can be a key, its section named for it and fitting its
 * slot, the switch's key the name, every fit key a real parameter of the section with
 * lower <= off <= upper inside its range, states and hooks that match its kind. */
td_status effect_check(const effect_desc *d, td_error *err);

/* Append d to l (checked; a name may appear once). */
td_status effect_list_add(effect_list *l, const effect_desc *d, td_error *err);

/* Position of the effect named name in l, or -1. */
int effect_list_find(const effect_list *l, const char *name);

/* Bind the switches and the sections of effects [first, l->n) of l into r, the effect_store
 * being at byte offset store of r's block. */
void effect_list_bind(const effect_list *l, int first, param_registry *r, size_t store);

/* The fit entry of key in d, or NULL (a parameter that is set, not fitted). */
const effect_fit *effect_fit_of(const effect_desc *d, const char *key);

/* The parameters of effect i of a store (for reading them: a hook gets them as r->par). */
const void *effect_params(const effect_store *s, int i);

/* ---------------------------------------------------------------- in an engine */

/* The effects switched on in an engine, and the stages any of them acts at. */
typedef struct effect_set {
    int n;
    effect_run r[EFFECT_MAX];
    unsigned stages;        /* EFFECT_AT_ bits */
    int nstate;             /* states of all blocks */
} effect_set;

enum {
    EFFECT_AT_PORT = 1u << 0,
    EFFECT_AT_FLOWS = 1u << 1,
    EFFECT_AT_GATE = 1u << 2,
    EFFECT_AT_COMBUSTION = 1u << 3,
    EFFECT_AT_HEAT = 1u << 4,
    EFFECT_AT_CYCLE = 1u << 5,
    EFFECT_AT_EVENT = 1u << 6,
    EFFECT_AT_INJECTION = 1u << 7,
    EFFECT_AT_AIRPATH = 1u << 8,
    EFFECT_AT_NON_AIR = 1u << 9
};

/* The set of the model effects of l switched on in store (each checked to apply, its setup
 * run), their state blocks laid out from state index iy0. */
td_status effect_set_build(effect_set *s, const effect_list *l, const effect_store *store,
                           const effect_env *env, int iy0, td_error *err);

/* States an effect has per cylinder and engine-level (its block: n_cyl ncyl + neng). */
int effect_block_size(const effect_desc *d, int n_cyl);

/* Index in the state vector of state o of cylinder k (k < 0: engine-level state o). */
int effect_state_index(const effect_run *r, int k, int o);

/* The effect and its state of state vector index i: *k the cylinder (-1 engine-level), *o the
 * state; NULL if i is not an effect's. */
const effect_state *effect_state_at(const effect_set *s, int i, const effect_run **r, int *k,
                                    int *o);

/* Stage dispatch (each does nothing for a set without effects at that stage). */
const vol_gas *effect_cyl_port(const effect_set *s, effect_cyl *e, vol_gas *buf);
void effect_cyl_flows(const effect_set *s, effect_cyl *e);
double effect_cyl_gate(const effect_set *s, effect_cyl *e);
void effect_cyl_combustion(const effect_set *s, effect_cyl *e);
void effect_cyl_heat(const effect_set *s, effect_cyl *e);
void effect_cyl_initial(const effect_set *s, effect_event *e, double *y);
void effect_cyl_cycle_start(const effect_set *s, effect_event *e, double *y);
/* The events of cylinder k due at its local angle theta (within tol): returns 1 if y changed. */
int effect_cyl_events(const effect_set *s, effect_event *e, double *y, double tol);
void effect_injection(const effect_set *s, int k, inj_event *e);
void effect_airpath(const effect_set *s, effect_air *e, const double *y, double *dy);
/* Unburned gas of cylinder k that is not air, kg. */
double effect_non_air(const effect_set *s, int k, const double *y);

#endif

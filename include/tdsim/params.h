/* td_params: the model's parameter block — what an engine is built from.
 *
 * td_params aggregates the parameter structs of the physics, air-path and engine modules, one
 * per INI section ([cylinder], [combustion], [turbo] ...), plus the engine's own layout
 * ([engine]) and operating point ([operating]), which are declared here, and the switches and
 * parameters of the model effects (effect.h: [effects] NAME = on, [NAME]).  td_params_registry
 * places each section in the block; the run layer's case block (case.h) embeds td_params and adds
 * the sections of the run (solver, steady state, what to simulate).  The block is filled by
 * cfg_load and never changed by the model.
 */
#ifndef TDSIM_PARAMS_H
#define TDSIM_PARAMS_H

#include "tdsim/airpath.h"
#include "tdsim/comb.h"
#include "tdsim/crank.h"
#include "tdsim/cyl.h"
#include "tdsim/effect.h"
#include "tdsim/fric.h"
#include "tdsim/gov.h"
#include "tdsim/ht.h"
#include "tdsim/inj.h"
#include "tdsim/load.h"
#include "tdsim/param.h"
#include "tdsim/pump.h"
#include "tdsim/tc.h"
#include "tdsim/thermo.h"
#include "tdsim/valve.h"

typedef struct engine_params { /* [engine] */
    int n_cyl;
    param_int_list firing_order;
    int airpath; /* airpath_kind */
} engine_params;

typedef struct operating_params { /* [operating] */
    double speed;     /* rad/s: fixed speed, or the initial speed */
    double rack;      /* m: initial rack (guess in governed mode, held in dynamometer mode) */
} operating_params;

extern const param_section engine_param_section;    /* [engine] */
extern const param_section operating_param_section; /* [operating] */

typedef struct td_params {
    thermo_params thermo;
    engine_params engine;
    cyl_params cyl;
    pc_params pc;
    valve_params iv, ev;
    ht_params ht;
    wall_params wall;
    comb_params comb;
    inj_params inj;
    injector_params injector;
    fuel_params fuel;
    fric_params fric;
    plenum_params plenum;
    operating_params op;
    crank_params crank;
    load_params load;
    gov_params gov;
    pump_params pump;
    ambient_params amb;
    intake_params intake;
    exhaust_params exhaust;
    compressor_params comp;
    turbine_params turb;
    turbo_params turbo;
    aftercooler_params ac;
    effect_store fx;            /* the model effects of effect_model_list, slot by slot */
} td_params;

/* Every model section, then the model effects' switches and sections, and their places in
 * td_params (the order of `tdsim params`); r is emptied first. */
void td_params_registry(param_registry *r);

/* Fill *p with every default. */
void td_params_defaults(td_params *p);

#endif

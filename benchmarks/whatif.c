/* What-if builds of the generated C: prototypes of generator changes, measured by
 * benchmarks/run.py.  Not shipped; generated/maglev.c is included unmodified.
 *
 *   -DWI_MINMAX    fmin/fmax of the printed kernels as inline comparisons instead of
 *                  libm calls (a printer change: OP_FMIN/OP_FMAX).
 *   -DWI_LIB_ONLY  only the (possibly WI_MINMAX) generated library.
 *   -DWI_CHECKED_API (whatif_checked.c) the loop calls the checked public API,
 *                  maglev_ref_sine + maglev_<controller> + maglev_plant_rhs per stage, from
 *                  its own translation unit, as maglev_sim.c did before fused stages (what-ifs A, B).
 *   otherwise      wi_simulate: maglev_simulate (same RK4, logs, checks and stop
 *                  reasons as maglev_sim.c) calling the generated *kernels*
 *                  directly, with the parameter vectors checked once per run
 *                  instead of at every call (an API change: unchecked kernels +
 *                  a parameter check function).
 *   -DWI_FUSED     additionally everything a stage evaluates (reference, controller,
 *                  plant, monitor) inlined into the simulator loop (GCC's flatten
 *                  attribute: what static inline kernels in a header included by
 *                  maglev_sim.c would allow), so the compiler can share sin/cos x1;
 *                  sin of the step's start state is reused by the monitor.
 *   -DWI_STAGE_KERNEL  instead of the three kernels, one fused stage kernel per
 *                  controller printed by benchmarks/fused.py with the project's own
 *                  printer (wi_stage_kernels.h: reference + controller + plant as one
 *                  CasADi function, so ca.cse shares sin/cos x1 and sin/cos(w t); it
 *                  also returns sin x1 for the monitor).  Implies WI_FUSED's reuse of
 *                  the start state's sin; with WI_FUSED also inlined into the loop.
 *   -DWI_PREPARE   with WI_STAGE_KERNEL: the kernels' parameter-only operations
 *                  (ca.extract_parametric) computed once per run by a prepare kernel.
 *   -DWI_SHIPPED_STAGE  with WI_STAGE_KERNEL: use the generator's own fused stage kernel
 *                  maglev_k_stage_<controller>(x, ref, plant, plant_ctrl, gains, umax, out)
 *                  of generated/maglev.c (if it has one) after the reference kernel, with
 *                  the parameters checked once per run (what-ifs H, I).
 *
 * Only the sine reference is implemented (the benchmark workload).
 */
#include <math.h>

#ifdef WI_CHECKED_API
#include "maglev.h" /* the loop only: the library is another translation unit */
#else
#ifdef WI_MINMAX
#define fmin(a, b) ((a) < (b) ? (a) : (b))
#define fmax(a, b) ((a) > (b) ? (a) : (b))
#endif
#include "maglev.c"
#endif

#ifndef WI_LIB_ONLY
#include "maglev_sim.h"

/* Layout of the generated kernels' output buffers (outputs, then aux values such as p):
 * passed by benchmarks/run.py from maglev_sym.codegen.spec, defaults = the layout without aux sin. */
#ifndef WI_NBUF_NESTED
#define WI_NBUF_NESTED 2
#endif
#ifndef WI_P_NESTED
#define WI_P_NESTED 1
#endif
#ifndef WI_NBUF_SLIDING
#define WI_NBUF_SLIDING 2
#endif
#ifndef WI_P_SLIDING
#define WI_P_SLIDING 1
#endif
#ifndef WI_NBUF_PLANT
#define WI_NBUF_PLANT 3
#endif
#ifndef WI_NBUF_REF
#define WI_NBUF_REF 4
#endif
#define WI_NBUF_CTRL (WI_NBUF_NESTED > WI_NBUF_SLIDING ? WI_NBUF_NESTED : WI_NBUF_SLIDING)

/* the wrappers' checks, written here so that only the kernels come from maglev.c */
static int wi_all_finite(const double *v, int n)
{
  int i;
  for (i = 0; i < n; ++i) {
    if (!isfinite(v[i])) {
      return 0;
    }
  }
  return 1;
}

static int wi_all_positive(const double *v, int n)
{
  int i;
  for (i = 0; i < n; ++i) {
    if (!(v[i] > 0.0)) {
      return 0;
    }
  }
  return 1;
}

#ifndef WI_CHECKED_API
static int wi_gap_ok(double angle)
{
  return fabs(sin(angle)) >= MAGLEV_SIN_MIN;
}
#endif

#if defined(WI_FUSED)
#define WI_STAGE static __attribute__((flatten))
#else
#define WI_STAGE static
#endif
#if defined(WI_FUSED) || defined(WI_STAGE_KERNEL)
#define WI_CARRY_SIN 1 /* the monitor reuses sin of the step's start state */
#endif

int wi_simulate(int controller, int reference, const double *x0, const double *plant_sim,
                const double *plant_ctrl, const double *gains, const double *refp, double dt,
                long n_steps, long hold, double u_max, double *t_log, double *x_log,
                double *u_log, double *xref_log, double *energy_log, long *n_rows,
                double *metrics);

typedef struct {
  int controller, limit;
  const double *plant_sim, *plant_ctrl, *gains, *refp;
  double u_max;
#ifdef WI_PREPARE
  double pre[64]; /* parameter-only subexpressions, once per run */
#endif
} wi_loop;

#ifdef WI_CHECKED_API
static int wi_ref(const wi_loop *L, double t, double *r)
{
  return maglev_ref_sine(&t, L->refp, r);
}

static int wi_ctrl(const wi_loop *L, const double *x, const double *r, double *u)
{
  double v;
  const int s = L->controller == MAGLEV_CTRL_NESTED
                    ? maglev_nested(x, r, L->plant_ctrl, L->gains, &v)
                    : maglev_sliding(x, r, L->plant_ctrl, L->gains, &v);
  if (s != MAGLEV_OK) {
    return s;
  }
  if (L->limit) {
    if (v > L->u_max) {
      v = L->u_max;
    } else if (v < -L->u_max) {
      v = -L->u_max;
    }
  }
  if (!(fabs(v) <= MAGLEV_BLOWUP)) {
    return MAGLEV_SIM_BLOWUP;
  }
  *u = v;
  return MAGLEV_OK;
}

static int wi_plant(const wi_loop *L, const double *x, double u, double *xdot)
{
  return maglev_plant_rhs(x, &u, L->plant_sim, xdot);
}

#else /* the kernels, called directly */
static int wi_ref(const wi_loop *L, double t, double *r)
{
  double buf[WI_NBUF_REF];
  int i;
  maglev_k_ref_sine(&t, L->refp, buf);
  for (i = 0; i < MAGLEV_NREF; ++i) {
    r[i] = buf[i];
  }
  return wi_all_finite(buf, WI_NBUF_REF) ? MAGLEV_OK : MAGLEV_ERR_OVERFLOW;
}

#ifndef WI_STAGE_KERNEL
static int wi_ctrl(const wi_loop *L, const double *x, const double *r, double *u)
{
  double buf[WI_NBUF_CTRL];
  const int ip = L->controller == MAGLEV_CTRL_NESTED ? WI_P_NESTED : WI_P_SLIDING;
  const int nb = L->controller == MAGLEV_CTRL_NESTED ? WI_NBUF_NESTED : WI_NBUF_SLIDING;
  if (!wi_all_finite(x, MAGLEV_NX)) {
    return MAGLEV_ERR_NONFINITE;
  }
  if (!wi_gap_ok(x[0])) {
    return MAGLEV_ERR_SINGULAR;
  }
  if (L->controller == MAGLEV_CTRL_NESTED) {
    maglev_k_nested(x, r, L->plant_ctrl, L->gains, buf);
  } else {
    maglev_k_sliding(x, r, L->plant_ctrl, L->gains, buf);
  }
  if (!(fabs(buf[ip]) >= MAGLEV_P_MIN)) {
    return MAGLEV_ERR_LOW_GAIN;
  }
  if (!wi_all_finite(buf, nb)) {
    return MAGLEV_ERR_OVERFLOW;
  }
  if (L->limit) {
    if (buf[0] > L->u_max) {
      buf[0] = L->u_max;
    } else if (buf[0] < -L->u_max) {
      buf[0] = -L->u_max;
    }
  }
  if (!(fabs(buf[0]) <= MAGLEV_BLOWUP)) {
    return MAGLEV_SIM_BLOWUP;
  }
  *u = buf[0];
  return MAGLEV_OK;
}
#endif

static int wi_plant(const wi_loop *L, const double *x, double u, double *xdot)
{
  double buf[WI_NBUF_PLANT];
  int i;
  if (!wi_all_finite(x, MAGLEV_NX)) {
    return MAGLEV_ERR_NONFINITE;
  }
  if (!wi_gap_ok(x[0])) {
    return MAGLEV_ERR_SINGULAR;
  }
  maglev_k_plant_rhs(x, &u, L->plant_sim, buf);
  for (i = 0; i < MAGLEV_NX; ++i) {
    xdot[i] = buf[i];
  }
  return wi_all_finite(buf, WI_NBUF_PLANT) ? MAGLEV_OK : MAGLEV_ERR_OVERFLOW;
}

#endif /* WI_CHECKED_API */

#ifndef WI_STAGE_KERNEL
/* RK4 stage j >= 1 at xs (continuous mode: monitor, reference, controller, plant) */
WI_STAGE int wi_stage(const wi_loop *L, const double *x, double sin_x, const double *xs_in,
                   double ts, long hold, double u_held, double *us_out, double *k)
{
  /* local copies: no aliasing with the outputs, so sin/cos x1 can be shared */
  const double xs[MAGLEV_NX] = {xs_in[0], xs_in[1], xs_in[2]};
  double r[MAGLEV_NREF], us = u_held;
  int status = MAGLEV_OK;
  if (hold == 0) {
#ifdef WI_CARRY_SIN
    const int gap_flip = (sin_x > 0.0) != (sin(xs[0]) > 0.0);
#else
    const int gap_flip = (sin(x[0]) > 0.0) != (sin(xs[0]) > 0.0);
    (void)sin_x;
#endif
    if (((x[2] > 0.0) != (xs[2] > 0.0)) && !gap_flip) {
      return MAGLEV_ERR_LOW_GAIN;
    }
    status = wi_ref(L, ts, r);
    if (status == MAGLEV_OK) {
      status = wi_ctrl(L, xs, r, &us);
    }
    /* plant in the same branch: every evaluation of sin/cos xs[0] is dominated by the
     * first, so the compiler can share one sincos */
    if (status == MAGLEV_OK) {
      status = wi_plant(L, xs, us, k);
    }
  } else {
    status = wi_plant(L, xs, us, k);
  }
  *us_out = us;
  return status;
}

/* step start: reference, state check, controller (or held input), plant */
WI_STAGE int wi_start(const wi_loop *L, const double *x_in, double t, long step, long hold,
                   double *u_held, double *u0_out, double *r, double *k)
{
  const double x[MAGLEV_NX] = {x_in[0], x_in[1], x_in[2]};
  double u0 = *u_held;
  int status = wi_ref(L, t, r);
  if (status == MAGLEV_OK &&
      !(isfinite(x[0]) && fabs(x[1]) <= MAGLEV_BLOWUP && fabs(x[2]) <= MAGLEV_BLOWUP)) {
    status = isfinite(x[1]) && isfinite(x[2]) ? MAGLEV_SIM_BLOWUP : MAGLEV_ERR_NONFINITE;
  }
  if (status == MAGLEV_OK) {
    if (hold == 0 || step % hold == 0) {
      status = wi_ctrl(L, x, r, &u0);
      if (status == MAGLEV_OK) {
        *u_held = u0;
        status = wi_plant(L, x, u0, k);
      }
    } else {
      status = wi_plant(L, x, u0, k);
    }
  }
  *u0_out = u0;
  return status;
}

#else /* WI_STAGE_KERNEL */
#ifdef WI_SHIPPED_STAGE
/* the generated fused stage: out = (xdot1, xdot2, xdot3, u, ..., sin x1, ..., p, ...) */
static int wi_eval(const wi_loop *L, const double *x, double t, double *u, double *xdot,
                   double *x1_ref, double *sin_x1)
{
  double r[MAGLEV_NREF], buf[WI_NBUF_STAGE];
  const double umax = L->limit ? L->u_max : 0.0;
  int status, i;
  *sin_x1 = 0.0;
  status = wi_ref(L, t, r);
  if (status != MAGLEV_OK) {
    return status;
  }
  *x1_ref = r[0];
  if (!wi_all_finite(x, MAGLEV_NX)) {
    return MAGLEV_ERR_NONFINITE;
  }
  if (L->controller == MAGLEV_CTRL_NESTED) {
    maglev_k_stage_nested(x, r, L->plant_sim, L->plant_ctrl, L->gains, &umax, buf);
  } else {
    maglev_k_stage_sliding(x, r, L->plant_sim, L->plant_ctrl, L->gains, &umax, buf);
  }
  *sin_x1 = buf[WI_STAGE_SIN];
  if (!(fabs(buf[WI_STAGE_SIN]) >= MAGLEV_SIN_MIN)) {
    return MAGLEV_ERR_SINGULAR;
  }
  if (!(fabs(buf[WI_STAGE_P]) >= MAGLEV_P_MIN)) {
    return MAGLEV_ERR_LOW_GAIN;
  }
  if (!wi_all_finite(buf, WI_NBUF_STAGE)) {
    return MAGLEV_ERR_OVERFLOW;
  }
  if (!(fabs(buf[WI_STAGE_U]) <= MAGLEV_BLOWUP)) {
    return MAGLEV_SIM_BLOWUP;
  }
  *u = buf[WI_STAGE_U];
  for (i = 0; i < MAGLEV_NX; ++i) {
    xdot[i] = buf[i];
  }
  return MAGLEV_OK;
}
#else
#include "wi_stage_kernels.h"

/* fused evaluation at (x, t): out = (u, p, x1*, sin x1, xdot1, xdot2, R x3 / L, L) */
static int wi_eval(const wi_loop *L, const double *x, double t, double *u, double *xdot,
                   double *x1_ref, double *sin_x1)
{
  double out[8], v;
  *sin_x1 = 0.0;
  if (!wi_all_finite(x, MAGLEV_NX)) {
    return MAGLEV_ERR_NONFINITE;
  }
#ifdef WI_PREPARE
  if (L->controller == MAGLEV_CTRL_NESTED) {
    wi_k_stage_nested(x, &t, L->refp, L->plant_ctrl, L->plant_sim, L->gains, L->pre, out);
  } else {
    wi_k_stage_sliding(x, &t, L->refp, L->plant_ctrl, L->plant_sim, L->gains, L->pre, out);
  }
#else
  if (L->controller == MAGLEV_CTRL_NESTED) {
    wi_k_stage_nested(x, &t, L->refp, L->plant_ctrl, L->plant_sim, L->gains, out);
  } else {
    wi_k_stage_sliding(x, &t, L->refp, L->plant_ctrl, L->plant_sim, L->gains, out);
  }
#endif
  *sin_x1 = out[3];
  *x1_ref = out[2];
  if (!(fabs(out[3]) >= MAGLEV_SIN_MIN)) {
    return MAGLEV_ERR_SINGULAR;
  }
  if (!(fabs(out[1]) >= MAGLEV_P_MIN)) {
    return MAGLEV_ERR_LOW_GAIN;
  }
  if (!wi_all_finite(out, 8)) {
    return MAGLEV_ERR_OVERFLOW;
  }
  v = out[0];
  if (L->limit) {
    if (v > L->u_max) {
      v = L->u_max;
    } else if (v < -L->u_max) {
      v = -L->u_max;
    }
  }
  if (!(fabs(v) <= MAGLEV_BLOWUP)) {
    return MAGLEV_SIM_BLOWUP;
  }
  *u = v;
  xdot[0] = out[4];
  xdot[1] = out[5];
  xdot[2] = v / out[7] - out[6]; /* u/L - R x3/L, as maglev_k_plant_rhs */
  return wi_all_finite(xdot, MAGLEV_NX) ? MAGLEV_OK : MAGLEV_ERR_OVERFLOW;
}
#endif /* WI_SHIPPED_STAGE */

/* RK4 stage j >= 1 at xs */
WI_STAGE int wi_stage(const wi_loop *L, const double *x, double sin_x, const double *xs_in,
                      double ts, long hold, double u_held, double *us_out, double *k)
{
  const double xs[MAGLEV_NX] = {xs_in[0], xs_in[1], xs_in[2]};
  double us = u_held, x1_ref, sin_s;
  int status;
  if (hold == 0) {
    status = wi_eval(L, xs, ts, &us, k, &x1_ref, &sin_s);
    /* the monitor takes precedence, as in maglev_sim.c where it runs first */
    if (((x[2] > 0.0) != (xs[2] > 0.0)) && ((sin_x > 0.0) == (sin_s > 0.0))) {
      status = MAGLEV_ERR_LOW_GAIN;
    }
  } else {
    status = wi_plant(L, xs, us, k);
  }
  *us_out = us;
  return status;
}

/* step start: state check, fused evaluation (or reference + plant with the held input) */
WI_STAGE int wi_start(const wi_loop *L, const double *x_in, double t, long step, long hold,
                      double *u_held, double *u0_out, double *r, double *k)
{
  const double x[MAGLEV_NX] = {x_in[0], x_in[1], x_in[2]};
  double u0 = *u_held, sin_s;
  int status;
  if (!(isfinite(x[0]) && fabs(x[1]) <= MAGLEV_BLOWUP && fabs(x[2]) <= MAGLEV_BLOWUP)) {
    status = isfinite(x[1]) && isfinite(x[2]) ? MAGLEV_SIM_BLOWUP : MAGLEV_ERR_NONFINITE;
  } else if (hold == 0 || step % hold == 0) {
    status = wi_eval(L, x, t, &u0, k, &r[0], &sin_s);
    if (status == MAGLEV_OK) {
      *u_held = u0;
    }
  } else {
    status = wi_ref(L, t, r);
    if (status == MAGLEV_OK) {
      status = wi_plant(L, x, u0, k);
    }
  }
  *u0_out = u0;
  return status;
}
#endif /* WI_STAGE_KERNEL */

static int wi_finite_positive(const double *v, int n)
{
  return !wi_all_finite(v, n) ? MAGLEV_ERR_NONFINITE
                                  : (wi_all_positive(v, n) ? MAGLEV_OK : MAGLEV_ERR_PARAM);
}

int wi_simulate(int controller, int reference, const double *x0, const double *plant_sim,
                const double *plant_ctrl, const double *gains, const double *refp, double dt,
                long n_steps, long hold, double u_max, double *t_log, double *x_log,
                double *u_log, double *xref_log, double *energy_log, long *n_rows,
                double *metrics)
{
  static const double c_stage[4] = {0.0, 0.5, 0.5, 1.0};
  static const double w_stage[4] = {1.0, 2.0, 2.0, 1.0};
  wi_loop L;
  double x[MAGLEV_NX], xs[MAGLEV_NX], k[4][MAGLEV_NX];
  double energy = 0.0, sum_e2 = 0.0, max_u = 0.0, e_last = 0.0, u_held = 0.0, t_stop = 0.0;
  double sin_x;
  long step, rows = 0;
  int status, i, j;
  const int ng = controller == MAGLEV_CTRL_NESTED ? MAGLEV_NNESTED : MAGLEV_NSLIDING;

  if (!x0 || !plant_sim || !plant_ctrl || !gains || !refp || !n_rows || !metrics) {
    return MAGLEV_ERR_NULL;
  }
  *n_rows = 0;
  if (!(dt > 0.0) || !isfinite(dt) || n_steps < 0 || hold < 0 ||
      (controller != MAGLEV_CTRL_NESTED && controller != MAGLEV_CTRL_SLIDING) ||
      reference != MAGLEV_REF_SINE) {
    return MAGLEV_SIM_BADARG;
  }
  /* the parameter checks of the generated wrappers, once per run */
  status = wi_all_finite(refp, MAGLEV_NSINE) ? MAGLEV_OK : MAGLEV_ERR_NONFINITE;
  if (status == MAGLEV_OK) {
    status = wi_finite_positive(plant_ctrl, MAGLEV_NPLANT);
  }
  if (status == MAGLEV_OK) {
    status = wi_finite_positive(gains, ng);
  }
  if (status == MAGLEV_OK && controller == MAGLEV_CTRL_NESTED &&
      !(gains[1] * gains[0] >= 2.0 * gains[2] * (1.0 - 1e-12))) {
    status = MAGLEV_ERR_PARAM;
  }
  if (status == MAGLEV_OK) {
    status = wi_finite_positive(plant_sim, MAGLEV_NPLANT);
  }
  for (i = 0; i < MAGLEV_NMETRICS; ++i) {
    metrics[i] = 0.0;
  }
  if (status != MAGLEV_OK) {
    return status;
  }
  L.controller = controller;
  L.plant_sim = plant_sim;
  L.plant_ctrl = plant_ctrl;
  L.gains = gains;
  L.refp = refp;
  L.limit = u_max > 0.0 && isfinite(u_max);
  L.u_max = u_max;
#ifdef WI_PREPARE
  for (i = 0; i < 64; ++i) {
    L.pre[i] = 0.0;
  }
  if (controller == MAGLEV_CTRL_NESTED) {
    wi_k_prepare_nested(refp, plant_ctrl, plant_sim, gains, L.pre);
  } else {
    wi_k_prepare_sliding(refp, plant_ctrl, plant_sim, gains, L.pre);
  }
#endif
  for (i = 0; i < MAGLEV_NX; ++i) {
    x[i] = x0[i];
  }
  sin_x = sin(x[0]);
  for (step = 0; step <= n_steps; ++step) {
    const double t = (double)step * dt;
    double r[MAGLEV_NREF], u0 = 0.0;
    t_stop = t;
    status = wi_start(&L, x, t, step, hold, &u_held, &u0, r, k[0]);
    if (status != MAGLEV_OK) {
      break;
    }
    if (t_log) {
      t_log[rows] = t;
    }
    if (x_log) {
      for (i = 0; i < MAGLEV_NX; ++i) {
        x_log[MAGLEV_NX * rows + i] = x[i];
      }
    }
    if (u_log) {
      u_log[rows] = u0;
    }
    if (xref_log) {
      xref_log[rows] = r[0];
    }
    if (energy_log) {
      energy_log[rows] = energy;
    }
    ++rows;
    e_last = x[0] - r[0];
    sum_e2 += e_last * e_last;
    if (fabs(u0) > max_u) {
      max_u = fabs(u0);
    }
    if (step == n_steps) {
      break;
    }
    energy += dt * w_stage[0] * u0 * u0 / 6.0;
    for (j = 1; j < 4; ++j) {
      double us;
      const double ts = t + c_stage[j] * dt;
      for (i = 0; i < MAGLEV_NX; ++i) {
        xs[i] = x[i] + c_stage[j] * dt * k[j - 1][i];
      }
      status = wi_stage(&L, x, sin_x, xs, ts, hold, u_held, &us, k[j]);
      if (status != MAGLEV_OK) {
        t_stop = ts;
        break;
      }
      energy += dt * w_stage[j] * us * us / 6.0;
    }
    if (status != MAGLEV_OK) {
      break;
    }
    for (i = 0; i < MAGLEV_NX; ++i) {
      xs[i] = x[i] + dt / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
    }
    {
      const double sin_new = sin(xs[0]);
#ifndef WI_CARRY_SIN
      sin_x = sin(x[0]); /* as maglev_sim.c: both sines at every monitor call */
#endif
      if (hold == 0 && ((x[2] > 0.0) != (xs[2] > 0.0)) && ((sin_x > 0.0) == (sin_new > 0.0))) {
        status = MAGLEV_ERR_LOW_GAIN;
        t_stop = t + dt;
        break;
      }
      sin_x = sin_new;
    }
    for (i = 0; i < MAGLEV_NX; ++i) {
      x[i] = xs[i];
    }
  }
  *n_rows = rows;
  metrics[0] = fabs(e_last);
  metrics[1] = rows > 0 ? sqrt(sum_e2 / (double)rows) : 0.0;
  metrics[2] = max_u;
  metrics[3] = energy;
  metrics[4] = t_stop;
  return status;
}
#endif /* WI_LIB_ONLY */

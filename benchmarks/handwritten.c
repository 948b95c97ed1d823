/* Hand-written closed loop; see handwritten.h.  Benchmark baseline, not part of the library. */
#include <math.h>

#include "handwritten.h"

#define HW_NPLANT 8
#define HW_SIN_MIN 1e-6 /* MAGLEV_SIN_MIN */
#define HW_P_MIN 1e-6   /* MAGLEV_P_MIN */
#define HW_BLOWUP 1e6   /* MAGLEV_BLOWUP */

/* plant parameters, combined once: alpha1 = Ce/(J l^2), alpha2 = m g r/J */
typedef struct {
  double a1, a2, L, R;
} hw_plant;

static void hw_plant_groups(const double *p, hw_plant *d)
{
  d->a1 = p[0] / (p[1] * p[2] * p[2]);
  d->a2 = p[4] * p[3] * p[5] / p[1];
  d->L = p[6];
  d->R = p[7];
}

static int hw_finite_all(const double *v, int n)
{
  int i;
  for (i = 0; i < n; ++i) {
    if (!isfinite(v[i])) {
      return 0;
    }
  }
  return 1;
}

static int hw_positive_all(const double *v, int n)
{
  int i;
  for (i = 0; i < n; ++i) {
    if (!(v[i] > 0.0)) {
      return 0;
    }
  }
  return 1;
}

/* status of a parameter vector: finite, positive (and alpha K >= 2 beta for nested) */
static int hw_plant_status(const double *p)
{
  if (!hw_finite_all(p, HW_NPLANT)) {
    return HW_ERR_NONFINITE;
  }
  return hw_positive_all(p, HW_NPLANT) ? HW_OK : HW_ERR_PARAM;
}

static int hw_gains_status(int controller, const double *g)
{
  const int n = controller == HW_CTRL_NESTED ? 4 : 3;
  if (!hw_finite_all(g, n)) {
    return HW_ERR_NONFINITE;
  }
  if (!hw_positive_all(g, n)) {
    return HW_ERR_PARAM;
  }
  if (controller == HW_CTRL_NESTED && !(g[1] * g[0] >= 2.0 * g[2] * (1.0 - 1e-12))) {
    return HW_ERR_PARAM;
  }
  return HW_OK;
}

static double hw_sat(double s, double level)
{
  return s < -level ? -level : (s > level ? level : s);
}

static double hw_sign(double s)
{
  return s < 0.0 ? -1.0 : (s > 0.0 ? 1.0 : 0.0);
}

/* The controllers, given sin x1 = s and cos x1 = c.  mag = alpha1 x3^2 / sin^2 x1 is
 * the magnetic part of F3 = x2'; h, p of F3' = h + p u (state form, any sign of x3):
 *   h = -2 (R/L) mag - x2 (2 mag cos x1 / sin x1 - alpha2 sin x1),
 *   p = 2 alpha1 x3 / (L sin^2 x1).                                           */
static double hw_nested_u(const hw_plant *d, const double *g, const double *x, double s, double c,
                       const double *r, double *p)
{
  const double K = g[0], alpha = g[1], beta = g[2], w = g[3];
  const double mag = d->a1 * x[2] * x[2] / (s * s);
  const double e1 = x[0] - r[0], e2 = x[1] - r[1], e3 = mag - d->a2 * c - r[2];
  const double q3 = e3 / (w * w), q2 = e2 / w + q3, q1 = e1 + 2.0 * e2 / w + q3;
  const double v = w * w * w * (-q3 - K * hw_sat((q2 + hw_sat(q1, beta)) / K, alpha));
  const double h = -2.0 * d->R / d->L * mag - x[1] * (2.0 * mag * c / s - d->a2 * s);
  *p = 2.0 * d->a1 * x[2] / (d->L * s * s);
  return (r[3] + v - h) / *p;
}

static double hw_sliding_u(const hw_plant *d, const double *g, const double *x, double s, double c,
                        const double *r, double *p)
{
  const double W = g[0], l1 = g[1], l2 = g[2];
  const double mag = d->a1 * x[2] * x[2] / (s * s);
  const double e1 = x[0] - r[0], e2 = x[1] - r[1], e3 = mag - d->a2 * c - r[2];
  const double sigma = e3 + l2 * e2 + l1 * e1;
  const double v = r[3] - l2 * e3 - l1 * e2 - W * hw_sign(sigma);
  const double h = -2.0 * d->R / d->L * mag - x[1] * (2.0 * mag * c / s - d->a2 * s);
  *p = 2.0 * d->a1 * x[2] / (d->L * s * s);
  return (v - h) / *p;
}

/* ---- the stateless API (same contract as the generated maglev_nested / maglev_sliding) ---- */
static int hw_controller(int controller, const double *x, const double *ref, const double *plant,
                         const double *gains, double *out)
{
  hw_plant d;
  double s, c, u, p;
  int st;
  if (!x || !ref || !plant || !gains || !out) {
    return HW_ERR_NULL;
  }
  if (!hw_finite_all(x, 3) || !hw_finite_all(ref, 4)) {
    return HW_ERR_NONFINITE;
  }
  st = hw_plant_status(plant);
  if (st == HW_OK) {
    st = hw_gains_status(controller, gains);
  }
  if (st != HW_OK) {
    return st;
  }
  s = sin(x[0]);
  c = cos(x[0]);
  if (!(fabs(s) >= HW_SIN_MIN)) {
    return HW_ERR_SINGULAR;
  }
  hw_plant_groups(plant, &d);
  u = controller == HW_CTRL_NESTED ? hw_nested_u(&d, gains, x, s, c, ref, &p)
                                   : hw_sliding_u(&d, gains, x, s, c, ref, &p);
  if (!(fabs(p) >= HW_P_MIN)) {
    return HW_ERR_LOW_GAIN;
  }
  if (!isfinite(u) || !isfinite(p)) {
    return HW_ERR_OVERFLOW;
  }
  out[0] = u;
  return HW_OK;
}

int hw_nested(const double *x, const double *ref, const double *plant, const double *gains,
              double *out)
{
  return hw_controller(HW_CTRL_NESTED, x, ref, plant, gains, out);
}

int hw_sliding(const double *x, const double *ref, const double *plant, const double *gains,
               double *out)
{
  return hw_controller(HW_CTRL_SLIDING, x, ref, plant, gains, out);
}

/* ---- the closed loop ---- */
typedef struct {
  int controller;
  hw_plant sim, ctrl;
  const double *gains;
  double c0, a, w, aw, aw2, aw3; /* sine: x1* = c0 + a sin(w t), a w^k */
  int limit;
  double u_max;
} hw_loop;

/* x1*, x1*', x1*'', x1*''' at t */
static int hw_reference(const hw_loop *L, double t, double *r)
{
  const double s = sin(L->w * t), c = cos(L->w * t);
  r[0] = L->c0 + L->a * s;
  r[1] = L->aw * c;
  r[2] = -L->aw2 * s;
  r[3] = -L->aw3 * c;
  return hw_finite_all(r, 4) ? HW_OK : HW_ERR_OVERFLOW;
}

/* controller at the finite state x (s, c = sin, cos x1): clip, blow-up check */
static int hw_control(const hw_loop *L, const double *x, double s, double c, const double *r,
                   double *u)
{
  double p, v;
  if (!(fabs(s) >= HW_SIN_MIN)) {
    return HW_ERR_SINGULAR;
  }
  v = L->controller == HW_CTRL_NESTED ? hw_nested_u(&L->ctrl, L->gains, x, s, c, r, &p)
                                      : hw_sliding_u(&L->ctrl, L->gains, x, s, c, r, &p);
  if (!(fabs(p) >= HW_P_MIN)) {
    return HW_ERR_LOW_GAIN;
  }
  if (!isfinite(v) || !isfinite(p)) {
    return HW_ERR_OVERFLOW;
  }
  if (L->limit) {
    if (v > L->u_max) {
      v = L->u_max;
    } else if (v < -L->u_max) {
      v = -L->u_max;
    }
  }
  if (!(fabs(v) <= HW_BLOWUP)) {
    return HW_SIM_BLOWUP;
  }
  *u = v;
  return HW_OK;
}

/* plant (1) at the finite state x with finite u */
static int hw_plant_eval(const hw_loop *L, const double *x, double s, double c, double u,
                         double *xdot)
{
  const hw_plant *d = &L->sim;
  if (!(fabs(s) >= HW_SIN_MIN)) {
    return HW_ERR_SINGULAR;
  }
  xdot[0] = x[1];
  xdot[1] = d->a1 * x[2] * x[2] / (s * s) - d->a2 * c;
  xdot[2] = (u - d->R * x[2]) / d->L;
  return hw_finite_all(xdot, 3) ? HW_OK : HW_ERR_OVERFLOW;
}

static int hw_crossed_zero_current(const double *x_from, double s_from, const double *x_to,
                                double s_to)
{
  return ((x_from[2] > 0.0) != (x_to[2] > 0.0)) && ((s_from > 0.0) == (s_to > 0.0));
}

int hw_simulate(int controller, int reference_id, const double *x0, const double *plant_sim,
                const double *plant_ctrl, const double *gains, const double *refp, double dt,
                long n_steps, long hold, double u_max, double *t_log, double *x_log,
                double *u_log, double *xref_log, double *energy_log, long *n_rows,
                double *metrics)
{
  static const double c_stage[4] = {0.0, 0.5, 0.5, 1.0};
  static const double w_stage[4] = {1.0, 2.0, 2.0, 1.0};
  hw_loop L;
  double x[3], xs[3], k[4][3];
  double s_x, c_x, s_s, c_s;
  double energy = 0.0, sum_e2 = 0.0, max_u = 0.0, e_last = 0.0, u_held = 0.0, t_stop = 0.0;
  long step, rows = 0;
  int status = HW_OK, i, j;

  if (!x0 || !plant_sim || !plant_ctrl || !gains || !refp || !n_rows || !metrics) {
    return HW_ERR_NULL;
  }
  *n_rows = 0;
  if (!(dt > 0.0) || !isfinite(dt) || n_steps < 0 || hold < 0 ||
      (controller != HW_CTRL_NESTED && controller != HW_CTRL_SLIDING) ||
      reference_id != HW_REF_SINE) {
    return HW_SIM_BADARG;
  }
  /* parameters: validated and combined once (the generated API does it per call) */
  status = hw_finite_all(refp, 3) ? HW_OK : HW_ERR_NONFINITE;
  if (status == HW_OK) {
    status = hw_plant_status(plant_ctrl);
  }
  if (status == HW_OK) {
    status = hw_gains_status(controller, gains);
  }
  if (status == HW_OK) {
    status = hw_plant_status(plant_sim);
  }
  if (status != HW_OK) {
    for (i = 0; i < 4; ++i) {
      metrics[i] = 0.0;
    }
    metrics[4] = 0.0;
    return status;
  }
  L.controller = controller;
  hw_plant_groups(plant_sim, &L.sim);
  hw_plant_groups(plant_ctrl, &L.ctrl);
  L.gains = gains;
  L.c0 = refp[0];
  L.a = refp[1];
  L.w = refp[2];
  L.aw = L.a * L.w;
  L.aw2 = L.aw * L.w;
  L.aw3 = L.aw2 * L.w;
  L.limit = u_max > 0.0 && isfinite(u_max);
  L.u_max = u_max;

  for (i = 0; i < 3; ++i) {
    x[i] = x0[i];
  }
  s_x = sin(x[0]);
  c_x = cos(x[0]);
  for (step = 0; step <= n_steps; ++step) {
    const double t = (double)step * dt;
    double r[4], u0 = 0.0;
    t_stop = t;
    status = hw_reference(&L, t, r);
    if (status == HW_OK && !(isfinite(x[0]) && fabs(x[1]) <= HW_BLOWUP &&
                             fabs(x[2]) <= HW_BLOWUP)) {
      status = isfinite(x[1]) && isfinite(x[2]) ? HW_SIM_BLOWUP : HW_ERR_NONFINITE;
    }
    if (status == HW_OK) {
      if (hold == 0 || step % hold == 0) {
        status = hw_control(&L, x, s_x, c_x, r, &u0);
        u_held = u0;
      } else {
        u0 = u_held;
      }
    }
    if (status == HW_OK) {
      status = hw_plant_eval(&L, x, s_x, c_x, u0, k[0]);
    }
    if (status != HW_OK) {
      break;
    }
    if (t_log) {
      t_log[rows] = t;
    }
    if (x_log) {
      for (i = 0; i < 3; ++i) {
        x_log[3 * rows + i] = x[i];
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
      double us = u_held;
      const double ts = t + c_stage[j] * dt;
      for (i = 0; i < 3; ++i) {
        xs[i] = x[i] + c_stage[j] * dt * k[j - 1][i];
      }
      s_s = sin(xs[0]);
      c_s = cos(xs[0]);
      if (hold == 0 && hw_crossed_zero_current(x, s_x, xs, s_s)) {
        status = HW_ERR_LOW_GAIN;
      } else if (!hw_finite_all(xs, 3)) {
        status = HW_ERR_NONFINITE;
      } else if (hold == 0) {
        status = hw_reference(&L, ts, r);
        if (status == HW_OK) {
          status = hw_control(&L, xs, s_s, c_s, r, &us);
        }
      }
      if (status == HW_OK) {
        status = hw_plant_eval(&L, xs, s_s, c_s, us, k[j]);
      }
      if (status != HW_OK) {
        t_stop = ts;
        break;
      }
      energy += dt * w_stage[j] * us * us / 6.0;
    }
    if (status != HW_OK) {
      break;
    }
    for (i = 0; i < 3; ++i) {
      xs[i] = x[i] + dt / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
    }
    s_s = sin(xs[0]);
    c_s = cos(xs[0]);
    if (hold == 0 && hw_crossed_zero_current(x, s_x, xs, s_s)) {
      status = HW_ERR_LOW_GAIN;
      t_stop = t + dt;
      break;
    }
    for (i = 0; i < 3; ++i) {
      x[i] = xs[i];
    }
    s_x = s_s;
    c_x = c_s;
  }
  *n_rows = rows;
  metrics[0] = fabs(e_last);
  metrics[1] = rows > 0 ? sqrt(sum_e2 / (double)rows) : 0.0;
  metrics[2] = max_u;
  metrics[3] = energy;
  metrics[4] = t_stop;
  return status;
}

long hw_simulate_batch(long n, int controller, int reference_id, const double *x0,
                       const double *plant_sim, const double *plant_ctrl, const double *gains,
                       const double *refp, double dt, long n_steps, long hold, double u_max,
                       double *metrics, int *status)
{
  const long ng = controller == HW_CTRL_NESTED ? 4 : 3;
  long i, nbad = 0;
  if (!x0 || !plant_sim || !plant_ctrl || !gains || !refp || !metrics || !status) {
    return -1;
  }
  for (i = 0; i < n; ++i) {
    long rows;
    status[i] = hw_simulate(controller, reference_id, x0 + 3 * i, plant_sim + HW_NPLANT * i,
                            plant_ctrl + HW_NPLANT * i, gains + ng * i, refp + 3 * i, dt, n_steps,
                            hold, u_max, 0, 0, 0, 0, 0, &rows, metrics + 5 * i);
    if (status[i] != HW_OK) {
      ++nbad;
    }
  }
  return nbad;
}

/* ---- the lean loop: the best closed loop we can write by hand (continuous-time control,
 * sine reference).  Parameters checked once per run and combined into the constants a
 * stage needs (reciprocals included: two divisions per stage, by sin^2 x1 and by x3);
 * the reference's sin/cos advanced from step to step by angle addition (t + dt/2 and
 * t + dt from t), evaluated afresh with sin/cos every HW_ANCHOR steps (as the generated
 * loop); one sincos per stage, shared by controller and plant; the state checked once
 * per step; per stage only what can fail there (singular, low gain, overflow, blow-up,
 * zero current); the component loops written out. */
#define HW_ANCHOR 32

typedef struct {
  double a1, a2, RL, iL, c0, a, aw, aw2, aw3, sh, ch, s1, c1;
  double K, iK, alpha, beta, w3, iw, i2w, iw2; /* nested: K, 1/K, alpha, beta, w^3, 1/w, 2/w, 1/w^2 */
  double W, l1, l2;                            /* sliding */
  double a1c, a2c, RLc2, kp, ikp;              /* the controller's model: a1, a2, 2 R/L,
                                                * 2 a1/L and its reciprocal */
} hw_lean;

static inline int hw_lean_stage(const hw_lean *P, int nested, const double *x, const double *r,
                                double *k, double *u_out, double *gap)
{
  const double s = sin(x[0]), c = cos(x[0]);
  const double s2 = s * s, x3 = x[2];
  double is2, x32, mag, e1, e2, e3, v, h, p, u;
  if (isnan((x[0] - x[0]) + (x[1] - x[1]) + (x[2] - x[2])) != 0) {
    return HW_ERR_NONFINITE;
  }
  if (!(fabs(s) >= HW_SIN_MIN)) {
    return HW_ERR_SINGULAR;
  }
  is2 = 1.0 / s2;
  x32 = x3 * x3 * is2;
  mag = P->a1c * x32;
  e1 = x[0] - r[0];
  e2 = x[1] - r[1];
  e3 = mag - P->a2c * c - r[2];
  if (nested) {
    const double q3 = e3 * P->iw2, q2 = e2 * P->iw + q3, q1 = e1 + e2 * P->i2w + q3;
    v = r[3] + P->w3 * (-q3 - P->K * hw_sat((q2 + hw_sat(q1, P->beta)) * P->iK, P->alpha));
  } else {
    const double sigma = e3 + P->l2 * e2 + P->l1 * e1;
    v = r[3] - P->l2 * e3 - P->l1 * e2 - P->W * hw_sign(sigma);
  }
  h = -P->RLc2 * mag - x[1] * (2.0 * mag * c - P->a2c * s2) * s * is2;
  p = P->kp * x3 * is2;
  if (!(fabs(p) >= HW_P_MIN)) {
    return HW_ERR_LOW_GAIN;
  }
  u = (v - h) * s2 * P->ikp / x3;
  k[0] = x[1];
  k[1] = P->a1 * x32 - P->a2 * c;
  k[2] = P->iL * u - P->RL * x3;
  if (isnan((k[1] - k[1]) + (k[2] - k[2]) + (p - p)) != 0) {
    return HW_ERR_OVERFLOW;
  }
  if (!(fabs(u) <= HW_BLOWUP)) {
    return isnan(u - u) ? HW_ERR_OVERFLOW : HW_SIM_BLOWUP;
  }
  *u_out = u;
  *gap = s;
  return HW_OK;
}

static inline void hw_lean_ref(const hw_lean *P, double s, double c, double *r)
{
  r[0] = P->c0 + P->a * s;
  r[1] = P->aw * c;
  r[2] = -P->aw2 * s;
  r[3] = -P->aw3 * c;
}

int hw_simulate_lean(int controller, int reference_id, const double *x0, const double *plant_sim,
                     const double *plant_ctrl, const double *gains, const double *refp,
                     double dt, long n_steps, long hold, double u_max, double *t_log,
                     double *x_log, double *u_log, double *xref_log, double *energy_log,
                     long *n_rows, double *metrics)
{
  hw_lean P;
  hw_plant d;
  double x[3], xs[3], k1[3], k2[3], k3[3], k4[3], r0[4], rh[4], r1[4];
  double energy = 0.0, sum_e2 = 0.0, max_u = 0.0, e_last = 0.0, t_stop = 0.0;
  double u0 = 0.0, us = 0.0, g0 = 0.0, gs = 0.0, sw = 0.0, cw = 1.0;
  const double h2 = 0.5 * dt, e1w = dt / 6.0, e2w = dt / 3.0;
  long step, rows = 0;
  int status = HW_OK, nested, i_pos, g_pos;
  (void)u_max;
  if (!x0 || !plant_sim || !plant_ctrl || !gains || !refp || !n_rows || !metrics) {
    return HW_ERR_NULL;
  }
  *n_rows = 0;
  if (!(dt > 0.0) || !isfinite(dt) || n_steps < 0 || hold != 0 ||
      (controller != HW_CTRL_NESTED && controller != HW_CTRL_SLIDING) ||
      reference_id != HW_REF_SINE) {
    return HW_SIM_BADARG;
  }
  nested = controller == HW_CTRL_NESTED;
  status = hw_finite_all(refp, 3) ? HW_OK : HW_ERR_NONFINITE;
  if (status == HW_OK) {
    status = hw_plant_status(plant_ctrl);
  }
  if (status == HW_OK) {
    status = hw_gains_status(controller, gains);
  }
  if (status == HW_OK) {
    status = hw_plant_status(plant_sim);
  }
  metrics[4] = 0.0;
  if (status != HW_OK) {
    return status;
  }
  hw_plant_groups(plant_sim, &d);
  P.a1 = d.a1;
  P.a2 = d.a2;
  P.RL = d.R / d.L;
  P.iL = 1.0 / d.L;
  hw_plant_groups(plant_ctrl, &d);
  P.a1c = d.a1;
  P.a2c = d.a2;
  P.RLc2 = 2.0 * d.R / d.L;
  P.kp = 2.0 * d.a1 / d.L;
  P.ikp = 1.0 / P.kp;
  if (nested) {
    P.K = gains[0];
    P.iK = 1.0 / gains[0];
    P.alpha = gains[1];
    P.beta = gains[2];
    P.w3 = gains[3] * gains[3] * gains[3];
    P.iw = 1.0 / gains[3];
    P.i2w = 2.0 / gains[3];
    P.iw2 = 1.0 / (gains[3] * gains[3]);
    P.W = P.l1 = P.l2 = 0.0;
  } else {
    P.W = gains[0];
    P.l1 = gains[1];
    P.l2 = gains[2];
    P.K = P.iK = P.alpha = P.beta = P.w3 = P.iw = P.i2w = P.iw2 = 0.0;
  }
  P.c0 = refp[0];
  P.a = refp[1];
  P.aw = P.a * refp[2];
  P.aw2 = P.aw * refp[2];
  P.aw3 = P.aw2 * refp[2];
  P.sh = sin(0.5 * dt * refp[2]);
  P.ch = cos(0.5 * dt * refp[2]);
  P.s1 = sin(dt * refp[2]);
  P.c1 = cos(dt * refp[2]);
  x[0] = x0[0];
  x[1] = x0[1];
  x[2] = x0[2];
  i_pos = g_pos = 0;
  for (step = 0; step <= n_steps; ++step) {
    const double t = (double)step * dt;
    double sa, ca;
    t_stop = t;
    if (step % HW_ANCHOR == 0) { /* else sw, cw and r0 are the last step's at t + dt */
      sw = sin(refp[2] * t);
      cw = cos(refp[2] * t);
      hw_lean_ref(&P, sw, cw, r0);
    }
    if (!(isfinite(x[0]) && fabs(x[1]) <= HW_BLOWUP && fabs(x[2]) <= HW_BLOWUP)) {
      status = isfinite(x[1]) && isfinite(x[2]) ? HW_SIM_BLOWUP : HW_ERR_NONFINITE;
      break;
    }
    status = hw_lean_stage(&P, nested, x, r0, k1, &u0, &g0);
    if (status == HW_OK && step > 0 && ((x[2] > 0.0) != i_pos) && ((g0 > 0.0) == g_pos)) {
      status = HW_ERR_LOW_GAIN; /* the previous step stepped over the zero current */
      t_stop = t;
    }
    if (status != HW_OK) {
      break;
    }
    i_pos = x[2] > 0.0;
    g_pos = g0 > 0.0;
    if (t_log) {
      t_log[rows] = t;
    }
    if (x_log) {
      x_log[3 * rows] = x[0];
      x_log[3 * rows + 1] = x[1];
      x_log[3 * rows + 2] = x[2];
    }
    if (u_log) {
      u_log[rows] = u0;
    }
    if (xref_log) {
      xref_log[rows] = r0[0];
    }
    if (energy_log) {
      energy_log[rows] = energy;
    }
    ++rows;
    e_last = x[0] - r0[0];
    sum_e2 += e_last * e_last;
    if (fabs(u0) > max_u) {
      max_u = fabs(u0);
    }
    if (step == n_steps) {
      break;
    }
    energy += e1w * (u0 * u0);
    sa = sw * P.ch + cw * P.sh;
    ca = cw * P.ch - sw * P.sh;
    hw_lean_ref(&P, sa, ca, rh);
    xs[0] = x[0] + h2 * k1[0];
    xs[1] = x[1] + h2 * k1[1];
    xs[2] = x[2] + h2 * k1[2];
    status = hw_lean_stage(&P, nested, xs, rh, k2, &us, &gs);
    if (status != HW_OK || (((xs[2] > 0.0) != i_pos) && ((gs > 0.0) == g_pos))) {
      status = status != HW_OK ? status : HW_ERR_LOW_GAIN;
      t_stop = t + h2;
      break;
    }
    energy += e2w * (us * us);
    xs[0] = x[0] + h2 * k2[0];
    xs[1] = x[1] + h2 * k2[1];
    xs[2] = x[2] + h2 * k2[2];
    status = hw_lean_stage(&P, nested, xs, rh, k3, &us, &gs);
    if (status != HW_OK || (((xs[2] > 0.0) != i_pos) && ((gs > 0.0) == g_pos))) {
      status = status != HW_OK ? status : HW_ERR_LOW_GAIN;
      t_stop = t + h2;
      break;
    }
    energy += e2w * (us * us);
    sa = sw * P.c1 + cw * P.s1;
    ca = cw * P.c1 - sw * P.s1;
    sw = sa;
    cw = ca;
    hw_lean_ref(&P, sw, cw, r1);
    xs[0] = x[0] + dt * k3[0];
    xs[1] = x[1] + dt * k3[1];
    xs[2] = x[2] + dt * k3[2];
    status = hw_lean_stage(&P, nested, xs, r1, k4, &us, &gs);
    if (status != HW_OK || (((xs[2] > 0.0) != i_pos) && ((gs > 0.0) == g_pos))) {
      status = status != HW_OK ? status : HW_ERR_LOW_GAIN;
      t_stop = (double)(step + 1) * dt;
      break;
    }
    energy += e1w * (us * us);
    x[0] += e1w * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]);
    x[1] += e1w * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]);
    x[2] += e1w * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]);
    r0[0] = r1[0]; /* the next step's reference, unless it is an anchor step */
    r0[1] = r1[1];
    r0[2] = r1[2];
    r0[3] = r1[3];
  }
  *n_rows = rows;
  metrics[0] = fabs(e_last);
  metrics[1] = rows > 0 ? sqrt(sum_e2 / (double)rows) : 0.0;
  metrics[2] = max_u;
  metrics[3] = energy;
  metrics[4] = t_stop;
  return status;
}

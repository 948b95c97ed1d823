/* Closed-loop RK4 simulator on the generated C API; see maglev_sim.h. */
#include <math.h>

#include "maglev_sim.h"

static int ref_eval(int reference, const double *refp, double t, double *r)
{
  if (reference == MAGLEV_REF_BEZIER) {
    return maglev_ref_bezier(&t, refp, r);
  }
  return maglev_ref_sine(&t, refp, r);
}

static int ctrl_eval(int controller, const double *x, const double *r,
                     const double *plant, const double *gains, double u_max,
                     double *u)
{
  int s = (controller == MAGLEV_CTRL_NESTED) ? maglev_nested(x, r, plant, gains, u)
                                             : maglev_sliding(x, r, plant, gains, u);
  if (s == MAGLEV_OK && u_max > 0.0 && isfinite(u_max)) {
    if (*u > u_max) {
      *u = u_max;
    } else if (*u < -u_max) {
      *u = -u_max;
    }
  }
  if (s == MAGLEV_OK && !(fabs(*u) <= MAGLEV_BLOWUP)) {
    s = MAGLEV_SIM_BLOWUP;
  }
  return s;
}

/* continuous-time control: one fused generated call gives xdot = f(x, u(x, r)) and u
 * (controller on plant_ctrl, limit umax, plant on plant_sim), sharing sin/cos and CSE */
static int stage_eval(int controller, const double *x, const double *r, const double *plant_sim,
                      const double *plant_ctrl, const double *gains, double umax,
                      double *xdot, double *u)
{
  double out[MAGLEV_NX + 1];
  int i;
  int s = (controller == MAGLEV_CTRL_NESTED)
              ? maglev_stage_nested(x, r, plant_sim, plant_ctrl, gains, &umax, out)
              : maglev_stage_sliding(x, r, plant_sim, plant_ctrl, gains, &umax, out);
  if (s == MAGLEV_OK && !(fabs(out[MAGLEV_NX]) <= MAGLEV_BLOWUP)) {
    s = MAGLEV_SIM_BLOWUP;
  }
  if (s == MAGLEV_OK) {
    for (i = 0; i < MAGLEV_NX; ++i) {
      xdot[i] = out[i];
    }
    *u = out[MAGLEV_NX];
  }
  return s;
}

/* Continuous-time control only: p = 2 alpha1 x3 / (L sin^2 x1) has the sign of x3.
 * If x3 changes sign while sin x1 does not, the exact trajectory passed through
 * p = 0, where the linearizing input is unbounded; RK4 just stepped over it.
 * (x3 and sin x1 changing sign together is the removable crossing of x1 = 0.) */
static int crossed_zero_current(const double *x_from, const double *x_to)
{
  const int x3_flip = (x_from[2] > 0.0) != (x_to[2] > 0.0);
  /* sin x1 changes sign iff x1 crossed a multiple of pi (no sin call needed) */
  const double pi = 3.14159265358979323846;
  const int gap_flip = floor(x_from[0] / pi) != floor(x_to[0] / pi);
  return x3_flip && !gap_flip;
}

static int state_ok(const double *x)
{
  return isfinite(x[0]) && fabs(x[1]) <= MAGLEV_BLOWUP && fabs(x[2]) <= MAGLEV_BLOWUP;
}

int maglev_simulate(int controller, int reference, const double *x0,
                    const double *plant_sim, const double *plant_ctrl,
                    const double *gains, const double *refp, double dt,
                    long n_steps, long hold, double u_max, double *t_log,
                    double *x_log, double *u_log, double *xref_log,
                    double *energy_log, long *n_rows, double *metrics)
{
  static const double c_stage[4] = {0.0, 0.5, 0.5, 1.0};
  static const double w_stage[4] = {1.0, 2.0, 2.0, 1.0};
  double x[MAGLEV_NX], xs[MAGLEV_NX], k[4][MAGLEV_NX], xdot[MAGLEV_NX];
  double energy = 0.0, e_step = 0.0, sum_e2 = 0.0, max_u = 0.0, e_last = 0.0, u_held = 0.0;
  double t_stop;
  const double umax = (u_max > 0.0 && isfinite(u_max)) ? u_max : 0.0; /* 0: no limit */
  long step, rows = 0;
  int status = MAGLEV_OK, i, j;

  if (!x0 || !plant_sim || !plant_ctrl || !gains || !refp || !n_rows || !metrics) {
    return MAGLEV_ERR_NULL;
  }
  *n_rows = 0;
  if (!(dt > 0.0) || !isfinite(dt) || n_steps < 0 || hold < 0 ||
      (controller != MAGLEV_CTRL_NESTED && controller != MAGLEV_CTRL_SLIDING) ||
      (reference != MAGLEV_REF_BEZIER && reference != MAGLEV_REF_SINE)) {
    return MAGLEV_SIM_BADARG;
  }
  for (i = 0; i < MAGLEV_NX; ++i) {
    x[i] = x0[i];
  }
  t_stop = 0.0;
  for (step = 0; step <= n_steps; ++step) {
    const double t = (double)step * dt;
    double r[MAGLEV_NREF], u0;
    t_stop = t;
    status = ref_eval(reference, refp, t, r);
    if (status == MAGLEV_OK && !state_ok(x)) {
      status = isfinite(x[1]) && isfinite(x[2]) ? MAGLEV_SIM_BLOWUP : MAGLEV_ERR_NONFINITE;
    }
    if (status == MAGLEV_OK && hold == 0) {
      status = stage_eval(controller, x, r, plant_sim, plant_ctrl, gains, umax, xdot, &u0);
    } else if (status == MAGLEV_OK) {
      if (step % hold == 0) {
        status = ctrl_eval(controller, x, r, plant_ctrl, gains, u_max, &u0);
        u_held = u0;
      } else {
        u0 = u_held;
      }
      if (status == MAGLEV_OK) {
        /* the plant must also be defined at the logged state */
        status = maglev_plant_rhs(x, &u0, plant_sim, xdot);
      }
    }
    if (status != MAGLEV_OK) {
      break;
    }
    /* log row `step`: the state at t and the input applied from t on */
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
    /* one RK4 step; its energy counts only if the whole step succeeds */
    e_step = 0.0;
    for (j = 0; j < 4; ++j) {
      double us;
      const double ts = t + c_stage[j] * dt;
      for (i = 0; i < MAGLEV_NX; ++i) {
        xs[i] = (j == 0) ? x[i] : x[i] + c_stage[j] * dt * k[j - 1][i];
      }
      if (j == 0) {
        us = u0;
      } else if (hold == 0 && crossed_zero_current(x, xs)) {
        status = MAGLEV_ERR_LOW_GAIN;
      } else if (hold == 0) {
        double rs[MAGLEV_NREF];
        status = ref_eval(reference, refp, ts, rs);
        if (status == MAGLEV_OK) {
          status = stage_eval(controller, xs, rs, plant_sim, plant_ctrl, gains, umax, k[j], &us);
        }
      } else {
        us = u_held;
        status = maglev_plant_rhs(xs, &us, plant_sim, k[j]);
      }
      if (status == MAGLEV_OK && j == 0) {
        for (i = 0; i < MAGLEV_NX; ++i) {
          k[0][i] = xdot[i]; /* already evaluated at the logged state */
        }
      }
      if (status != MAGLEV_OK) {
        t_stop = ts;
        break;
      }
      e_step += dt * w_stage[j] * us * us / 6.0;
    }
    if (status != MAGLEV_OK) {
      break;
    }
    for (i = 0; i < MAGLEV_NX; ++i) {
      xs[i] = x[i] + dt / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
    }
    if (hold == 0 && crossed_zero_current(x, xs)) {
      status = MAGLEV_ERR_LOW_GAIN;
      t_stop = t + dt;
      break;
    }
    for (i = 0; i < MAGLEV_NX; ++i) {
      x[i] = xs[i];
    }
    energy += e_step;
  }
  *n_rows = rows;
  /* no logged row (stopped at the first evaluation): the error metrics are undefined */
  metrics[0] = rows > 0 ? fabs(e_last) : NAN;
  metrics[1] = rows > 0 ? sqrt(sum_e2 / (double)rows) : NAN;
  metrics[2] = rows > 0 ? max_u : NAN;
  metrics[3] = energy;
  metrics[4] = t_stop;
  return status;
}

long maglev_simulate_batch(long n, int controller, int reference,
                           const double *x0, const double *plant_sim,
                           const double *plant_ctrl, const double *gains,
                           const double *refp, double dt, long n_steps,
                           long hold, double u_max, double *metrics,
                           int *status)
{
  const long ng = (controller == MAGLEV_CTRL_NESTED) ? MAGLEV_NNESTED : MAGLEV_NSLIDING;
  const long nr = (reference == MAGLEV_REF_BEZIER) ? MAGLEV_NBEZIER : MAGLEV_NSINE;
  long i, nbad = 0;
  if (!x0 || !plant_sim || !plant_ctrl || !gains || !refp || !metrics || !status) {
    return -1;
  }
  for (i = 0; i < n; ++i) {
    long rows;
    status[i] = maglev_simulate(controller, reference, x0 + 3 * i, plant_sim + MAGLEV_NPLANT * i,
                                plant_ctrl + MAGLEV_NPLANT * i, gains + ng * i, refp + nr * i,
                                dt, n_steps, hold, u_max, 0, 0, 0, 0, 0, &rows,
                                metrics + MAGLEV_NMETRICS * i);
    if (status[i] != MAGLEV_OK) {
      ++nbad;
    }
  }
  return nbad;
}

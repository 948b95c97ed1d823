"""The fixed C text of the generated simulator's loops, with placeholders to substitute.

One job: hold the C templates -- the continuous-time RK4 loop (``LOOP``, with its
reference carry ``CARRY``), the zero-order-hold loop on the checked API (``HELD``) and
the batch entry point (``BATCH``).  :mod:`.sim_loop` specialises them per plant,
controller, reference and model.
"""

from __future__ import annotations

__all__ = ["LOOP", "HELD", "CARRY", "BATCH"]

# One continuous-time loop, specialised per controller, reference and model (RUN_, STAGE_,
# REF_); H_ / MPX_: the helpers' and macros' prefixes; IU_, IGAP_, IC_: indices of u and
# the gap in the stage outputs and of the current in the state.  The operations of the
# checked loop it replaced, with the reference evaluated once per distinct time: stages 2
# and 3 share t + dt/2, and the last stage runs at the next step's time (step + 1) dt, so
# its reference is the next step's (CARRY).  The loops over the state's components are
# written out by sim_loop.unroll.  The state holds k = x_n / G for the current (the
# regular form, codegen/sim_kform.py; x0 and the logs hold x_n = k G).  The stage kernel
# writes the gap and the singular-crossing flag first, then checks the regularised gain p
# before what divides by k (its status ks; on failure only those outputs are written); the
# loop reports the singular crossing (H_gap_crossed), then ks, in its stop-reason order.
# The checks at the end of a step (zero-current and singular crossings) are made at the
# start of the next one, where the kernel has the new gap, before anything else of it.
LOOP = r"""static int RUN_(const double *x0, const double *q, const double *qr, int st_par,
                 int st_ref, double umax, double dt, long n_steps, double *t_log,
                 double *x_log, double *u_log, double *xref_log, double *energy_log,
                 long *n_rows, double *metrics)
{
  double x[MPX_NX]; /* the state with k = x_n / G for the current (finite at G = 0) */
  double xl[MPX_NX]; /* the state as logged and checked: x_n = k G */
  double xs[MPX_NX];
  double k1[MPX_NX];
  double k2[MPX_NX];
  double k3[MPX_NX];
  double k4[MPX_NX];
  double o[MPX_SIM_NO];
  double r0[MPX_NREF];
  double rh[MPX_NREF];
  double r1[MPX_NREF];
  double energy = 0.0;
  double e_step = 0.0;
  double e_sum;
  double sum_e2 = 0.0;
  double max_u = 0.0;
  double e_last = 0.0;
  double t_stop = 0.0;
  double t_prev = 0.0;
  double t4 = 0.0;
  long step;
  long rows = 0;
  int status = MPX_OK;
  int st_r1 = MPX_OK;
  int carry = 0;
  int i_pos = 0;
  int g_pos = 0;
  int ks;
  int i;

  for (i = 0; i < MPX_NX; ++i) {
    x[i] = x0[i];
  }
  {
    double g0 = 0.0;
    if (isfinite(x0[0]) != 0) {
      GAPFN_(x0, &g0);
    }
    g_pos = g0 > 0.0;
    if (fabs(g0) >= GAPMIN_) {
      x[IC_] = x0[IC_] / g0;
    } else if (st_par == MPX_OK) {
      st_par = MPX_ERR_SINGULAR; /* x0 on the gap: k = x_n / G cannot be formed */
    }
  }
  for (i = 0; i < MPX_NREF; ++i) { /* read (by a kernel whose result is discarded) only
                                      * after a failed evaluation */
    r0[i] = 0.0;
    rh[i] = 0.0;
    r1[i] = 0.0;
  }
  for (i = 0; i < (int)(sizeof(o) / sizeof(o[0])); ++i) { /* a kernel whose guard fails
                                                            * writes only the guards' outputs */
    o[i] = 0.0;
  }
  for (step = 0; step <= n_steps; ++step) {
    const double t = (double)step * dt;
    double u0;
    double us;
    double ts;
    int st_r0;
    int st_rh;
    if (carry != 0) {
      for (i = 0; i < MPX_NREF; ++i) {
        r0[i] = r1[i];
      }
      st_r0 = st_r1;
    } else {
      st_r0 = REF_(t, st_ref, qr, r0);
    }
    ks = STAGE_(x, r0, &umax, q, o);
    for (i = 0; i < MPX_NX; ++i) {
      xl[i] = x[i];
    }
    xl[IC_] = x[IC_] * o[IGAP_]; /* the kernel's gap: written whatever its status */
    if (H_gap_crossed(g_pos, o) != 0) { /* at, or over since the last step, a singular gap */
      status = MPX_ERR_SINGULAR;
      t_stop = step > 0 ? t_prev + dt : t;
      break;
    }
    if (step > 0) {
      /* end of the previous step: did it step over the zero current (k changed sign)? */
      if (H_crossed(i_pos, x[IC_]) != 0) {
        status = MPX_ERR_LOW_GAIN;
        t_stop = t_prev + dt;
        break;
      }
      energy += e_step;
    }
    t_stop = t;
    status = st_r0;
    if (status == MPX_OK && H_state_ok(xl) == 0) {
      status = H_state_finite(xl) != 0 ? MPX_SIM_BLOWUP : MPX_ERR_NONFINITE;
    }
    if (status == MPX_OK) {
      status = st_par;
    }
    if (status == MPX_OK) {
      status = H_check(o, ks);
    }
    if (status != MPX_OK) {
      break;
    }
    u0 = o[IU_];
    i_pos = x[IC_] > 0.0;
    g_pos = o[IGAP_] > 0.0;
    for (i = 0; i < MPX_NX; ++i) {
      k1[i] = o[i];
    }
    /* log row `step`: the state at t and the input applied from t on */
    if (t_log) {
      t_log[rows] = t;
    }
    if (x_log) {
      for (i = 0; i < MPX_NX; ++i) {
        x_log[MPX_NX * rows + i] = xl[i];
      }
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
    /* one RK4 step; its energy counts only if the whole step succeeds */
    e_sum = u0 * u0; /* the RK4-weighted sum of the stages' u^2; times dt / 6 at the end */
    /* stage 2 at t + dt/2 */
    ts = t + 0.5 * dt;
    for (i = 0; i < MPX_NX; ++i) {
      xs[i] = x[i] + 0.5 * dt * k1[i];
    }
    st_rh = REF_(ts, st_ref, qr, rh);
    ks = STAGE_(xs, rh, &umax, q, o);
    status = H_stage_status(i_pos, g_pos, xs, o, ks, st_rh);
    if (status != MPX_OK) {
      t_stop = ts;
      break;
    }
    us = o[IU_];
    for (i = 0; i < MPX_NX; ++i) {
      k2[i] = o[i];
    }
    e_sum += 2.0 * us * us;
    /* stage 3 at t + dt/2: the same reference */
    for (i = 0; i < MPX_NX; ++i) {
      xs[i] = x[i] + 0.5 * dt * k2[i];
    }
    ks = STAGE_(xs, rh, &umax, q, o);
    status = H_stage_status(i_pos, g_pos, xs, o, ks, st_rh);
    if (status != MPX_OK) {
      t_stop = ts;
      break;
    }
    us = o[IU_];
    for (i = 0; i < MPX_NX; ++i) {
      k3[i] = o[i];
    }
    e_sum += 2.0 * us * us;
    /* stage 4 at t + dt */
    t4 = (double)(step + 1) * dt; /* the next step's time: its reference is carried over */
    for (i = 0; i < MPX_NX; ++i) {
      xs[i] = x[i] + 1.0 * dt * k3[i];
    }
    st_r1 = REF_(t4, st_ref, qr, r1);
    ks = STAGE_(xs, r1, &umax, q, o);
    status = H_stage_status(i_pos, g_pos, xs, o, ks, st_r1);
    if (status != MPX_OK) {
      t_stop = t4;
      break;
    }
    us = o[IU_];
    for (i = 0; i < MPX_NX; ++i) {
      k4[i] = o[i];
    }
    e_sum += us * us;
    e_step = dt / 6.0 * e_sum;
    for (i = 0; i < MPX_NX; ++i) {
      x[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    t_prev = t;
CARRY_
  }
  *n_rows = rows;
  if (x_log && rows > 0) {
    x_log[IC_] = x0[IC_]; /* row 0 is x0 itself (k G gives its current to 1 ulp) */
  }
  /* no logged row (stopped at the first evaluation): the error metrics are undefined */
  metrics[0] = rows > 0 ? fabs(e_last) : (double)NAN;
  metrics[1] = rows > 0 ? sqrt(sum_e2 / (double)rows) : (double)NAN;
  metrics[2] = rows > 0 ? max_u : (double)NAN;
  metrics[3] = energy;
  metrics[4] = t_stop;
  return status;
}"""


# The zero-order-hold loop: controller once per hold period, plant at every stage, both
# through the checked API (parameters re-validated per call; no zero-current monitor:
# the input is held, so p = 0 is not a singularity of the sampled loop).  NZ_: the
# largest number of controller states (at least 1); a controller's states z are updated
# at the sample instants by forward Euler, z(t_k + Ts) = z(t_k) + Ts z'(t_k).
HELD = r"""static int H_held(int controller, int reference, const double *x0,
                  const double *plant_sim, const double *plant_ctrl,
                  const double *gains, const double *refp, double dt,
                  long n_steps, long hold, double u_max, double *t_log,
                  double *x_log, double *u_log, double *xref_log,
                  double *energy_log, long *n_rows, double *metrics)
{
  static const double c_stage[4] = {0.0, 0.5, 0.5, 1.0};
  static const double w_stage[4] = {1.0, 2.0, 2.0, 1.0};
  double x[MPX_NX], xs[MPX_NX], k[4][MPX_NX];
  double z[NZ_], zdot[NZ_]; /* the controller's states (if any), z(0) = 0 */
  double energy = 0.0, e_step = 0.0, e_sum, sum_e2 = 0.0, max_u = 0.0, e_last = 0.0, u_held = 0.0;
  double t_stop = 0.0;
  long step, rows = 0;
  int status = MPX_OK, i, j;

  for (i = 0; i < MPX_NX; ++i) {
    x[i] = x0[i];
  }
  for (i = 0; i < NZ_; ++i) {
    z[i] = 0.0;
    zdot[i] = 0.0;
  }
  for (step = 0; step <= n_steps; ++step) {
    const double t = (double)step * dt;
    double r[MPX_NREF], u0 = 0.0;
    t_stop = t;
    status = ref_eval(reference, refp, t, r);
    if (status == MPX_OK && H_state_ok(x) == 0) {
      status = H_state_finite(x) != 0 ? MPX_SIM_BLOWUP : MPX_ERR_NONFINITE;
    }
    if (status == MPX_OK) {
      if (step % hold == 0) {
        status = ctrl_eval(controller, x, z, r, plant_ctrl, gains, u_max, &u0, zdot);
        u_held = u0;
        /* the controller's states: forward Euler over the hold period, z += Ts z' */
        for (i = 0; i < NZ_; ++i) {
          z[i] += ((double)hold * dt) * zdot[i];
        }
      } else {
        u0 = u_held;
      }
      if (status == MPX_OK) {
        /* the plant must also be defined at the logged state */
        status = PFX_plant_rhs(x, &u0, plant_sim, k[0]);
      }
    }
    if (status != MPX_OK) {
      break;
    }
    /* log row `step`: the state at t and the input applied from t on */
    if (t_log) {
      t_log[rows] = t;
    }
    if (x_log) {
      for (i = 0; i < MPX_NX; ++i) {
        x_log[MPX_NX * rows + i] = x[i];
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
    e_sum = 0.0;
    for (j = 0; j < 4; ++j) {
      double us = u_held;
      const double ts = t + c_stage[j] * dt;
      if (j > 0) {
        for (i = 0; i < MPX_NX; ++i) {
          xs[i] = x[i] + c_stage[j] * dt * k[j - 1][i];
        }
        status = PFX_plant_rhs(xs, &us, plant_sim, k[j]);
      }
      if (status != MPX_OK) {
        t_stop = ts;
        break;
      }
      e_sum += w_stage[j] * us * us;
    }
    e_step = dt / 6.0 * e_sum;
    if (status != MPX_OK) {
      break;
    }
    for (i = 0; i < MPX_NX; ++i) {
      x[i] = x[i] + dt / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
    }
    energy += e_step;
  }
  *n_rows = rows;
  /* no logged row (stopped at the first evaluation): the error metrics are undefined */
  metrics[0] = rows > 0 ? fabs(e_last) : (double)NAN;
  metrics[1] = rows > 0 ? sqrt(sum_e2 / (double)rows) : (double)NAN;
  metrics[2] = rows > 0 ? max_u : (double)NAN;
  metrics[3] = energy;
  metrics[4] = t_stop;
  return status;
}"""


CARRY = """    {
      const double t_next = (double)(step + 1) * dt;
      carry = !(t_next < t4) && !(t_next > t4);
    }
"""
LOOP = LOOP.replace("CARRY_\n", CARRY)


BATCH = r"""long PFX_simulate_batch(long n, int controller, int reference,
                           const double *x0, const double *plant_sim,
                           const double *plant_ctrl, const double *gains,
                           const double *refp, double dt, long n_steps,
                           long hold, double u_max, double *metrics,
                           int *status)
{
  const long ng = gains_length(controller);
  const long nr = ref_length(reference);
  long i, nbad = 0;
  if (!x0 || !plant_sim || !plant_ctrl || !gains || !refp || !metrics || !status) {
    return -1;
  }
  for (i = 0; i < n; ++i) {
    long rows;
    /* an unknown id gives MPX_SIM_BADARG in every row (no row is read) */
    status[i] = PFX_simulate(controller, reference, x0 + MPX_NX * i,
                             plant_sim + MPX_NPLANT * i, plant_ctrl + MPX_NPLANT * i,
                             gains + (ng > 0 ? ng : 0) * i, refp + (nr > 0 ? nr : 0) * i,
                             dt, n_steps, hold, u_max, 0, 0, 0, 0, 0, &rows,
                             metrics + MPX_NMETRICS * i);
    if (status[i] != MPX_OK) {
      ++nbad;
    }
  }
  return nbad;
}"""

/* Hand-written C version of the maglev closed loop (benchmark baseline only).
 *
 * What a C programmer would write from the derivation without the generator:
 * the same formulas (h, p, the nested-saturation and sliding-mode inputs, the
 * plant (1), the sine reference), runtime parameter and gain vectors like the
 * generated API, the same RK4 and the same admissibility checks and stop
 * reasons as maglev_sym/csrc/maglev_sim.c.  Written by hand: sin/cos of the
 * beam angle computed once per RK4 stage and shared by the controller, the
 * plant and the zero-current crossing monitor; parameter vectors validated and
 * parameter groups (alpha1, alpha2, ...) formed once per run; saturation as an
 * inline comparison.  Status codes have the values of maglev.h / maglev_sim.h.
 *
 * Only the sine reference (the benchmark workload) is implemented; the Bezier
 * reference id returns HW_SIM_BADARG.
 */
#ifndef HANDWRITTEN_H
#define HANDWRITTEN_H

#define HW_OK 0
#define HW_ERR_NONFINITE 1
#define HW_ERR_PARAM 2
#define HW_ERR_SINGULAR 3
#define HW_ERR_LOW_GAIN 4
#define HW_ERR_OVERFLOW 6
#define HW_ERR_NULL 7
#define HW_SIM_BLOWUP 8
#define HW_SIM_BADARG 9

#define HW_CTRL_NESTED 0
#define HW_CTRL_SLIDING 1
#define HW_REF_SINE 1

/* Same contract as maglev_nested / maglev_sliding of the generated maglev.h:
 * x[3], ref[4], plant[8], gains[4] (K, alpha, beta, omega) or [3] (W, lambda1,
 * lambda2); checks NULL, finiteness, parameters, air gap, |p|, overflow; out[0]
 * is written only on success. Stateless, so the parameters are checked and
 * combined at every call, like the generated function. */
int hw_nested(const double *x, const double *ref, const double *plant, const double *gains,
              double *out);
int hw_sliding(const double *x, const double *ref, const double *plant, const double *gains,
               double *out);

/* Same signature, logs, metrics and stop reasons as maglev_simulate (maglev_sim.h). */
int hw_simulate(int controller, int reference, const double *x0, const double *plant_sim,
                const double *plant_ctrl, const double *gains, const double *refp, double dt,
                long n_steps, long hold, double u_max, double *t_log, double *x_log,
                double *u_log, double *xref_log, double *energy_log, long *n_rows,
                double *metrics);

/* The lean loop: the same arguments; continuous-time control (hold = 0) and the sine
 * reference only, no voltage limit. Parameters checked and combined once per run, the
 * reference's sin/cos advanced by angle addition (afresh every 32 steps), one sincos
 * per stage. */
int hw_simulate_lean(int controller, int reference, const double *x0, const double *plant_sim,
                     const double *plant_ctrl, const double *gains, const double *refp,
                     double dt, long n_steps, long hold, double u_max, double *t_log,
                     double *x_log, double *u_log, double *xref_log, double *energy_log,
                     long *n_rows, double *metrics);

/* Same as maglev_simulate_batch. */
long hw_simulate_batch(long n, int controller, int reference, const double *x0,
                       const double *plant_sim, const double *plant_ctrl, const double *gains,
                       const double *refp, double dt, long n_steps, long hold, double u_max,
                       double *metrics, int *status);

#endif /* HANDWRITTEN_H */

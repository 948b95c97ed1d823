/* Closed-loop simulator on the generated controller (hand-written, not generated).
 *
 * Fixed-step classic RK4; the controller is evaluated at every RK4 stage
 * (continuous-time control, as in Section 4 of the paper) or, in sampled-data
 * mode, once per hold period and held (zero-order hold), optionally clipped
 * to |u| <= u_max. No heap, no global state, no stdio.
 */
#ifndef MAGLEV_SIM_H
#define MAGLEV_SIM_H

#include "maglev.h"

#define MAGLEV_CTRL_NESTED 0
#define MAGLEV_CTRL_SLIDING 1
#define MAGLEV_REF_BEZIER 0
#define MAGLEV_REF_SINE 1

/* Stop reasons: the MAGLEV_OK / MAGLEV_ERR_* codes of the controller or plant
 * evaluation that failed, plus: */
#define MAGLEV_SIM_BLOWUP 8   /* |x2|, |x3| or |u| exceeded MAGLEV_BLOWUP */
#define MAGLEV_SIM_BADARG 9   /* dt <= 0, n_steps < 0, hold < 0, unknown id */
#define MAGLEV_BLOWUP 1e6

/* metrics[MAGLEV_NMETRICS]: final |e|, RMS e, max |u|, int u^2 dt, t_stop */
#define MAGLEV_NMETRICS 5

/* Simulate n_steps steps of size dt from x0.
 *   plant_sim:  parameters of the simulated plant   [MAGLEV_NPLANT]
 *   plant_ctrl: parameters the controller believes  [MAGLEV_NPLANT]
 *   gains: nested [MAGLEV_NNESTED] or sliding [MAGLEV_NSLIDING]
 *   refp: Bezier [MAGLEV_NBEZIER] or sine [MAGLEV_NSINE] parameters
 *   hold: 0 = controller at every RK4 stage; k >= 1 = ZOH, period k*dt
 *   u_max: voltage limit, <= 0 or infinite = none
 * Logs (each may be NULL; else n_steps+1 rows): t, x (3 per row), u at the
 * step start, x1*, cumulative int u^2 dt (RK4-weighted stage average).
 * *n_rows receives the number of rows written (all rows up to the stop).
 * Returns MAGLEV_OK if the run completed, otherwise the stop reason; the
 * time of the failing evaluation is metrics[4]. */
int maglev_simulate(int controller, int reference, const double *x0,
                    const double *plant_sim, const double *plant_ctrl,
                    const double *gains, const double *refp, double dt,
                    long n_steps, long hold, double u_max, double *t_log,
                    double *x_log, double *u_log, double *xref_log,
                    double *energy_log, long *n_rows, double *metrics);

/* n independent runs; each argument array has n rows (x0: 3, plant_*: 8,
 * gains: 4 or 3, refp: 4 or 3, metrics: 5); status[i] is the stop reason.
 * Returns the number of runs that did not complete. */
long maglev_simulate_batch(long n, int controller, int reference,
                           const double *x0, const double *plant_sim,
                           const double *plant_ctrl, const double *gains,
                           const double *refp, double dt, long n_steps,
                           long hold, double u_max, double *metrics,
                           int *status);

#endif /* MAGLEV_SIM_H */

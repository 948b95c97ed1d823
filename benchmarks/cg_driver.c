/* Driver for instruction counts under valgrind --tool=callgrind (benchmarks/run.py and
 * tests/test_perf_budget.py).
 *
 *   cg_driver IMPL CONTROLLER REFERENCE N [MODEL]
 *     IMPL        gen (generated/maglev.c + maglev_sim.c) | hw (benchmarks/handwritten.c)
 *     CONTROLLER  nested | sliding
 *     REFERENCE   sine | bezier (hw: sine only)
 *     N           RK4 steps of one closed-loop run, dt = 1 ms, logs on
 *     MODEL       nominal (default: plant_ctrl = plant) | mismatch (controller's model
 *                 with m 10 % heavier, its L exact: the exact_l kernels) | mismatch_l
 *                 (m 10 % heavier and L 1e-9 relative off: the same trajectory to ~1e-9,
 *                 on the general kernels)
 * x0 = (0.4, 0, 6.5); every parameter is the header's MAGLEV_DEFAULT_<kind>.
 * Per-step counts are differences of two runs (N = 10000 minus N = 0), so process
 * start-up, dynamic linking and set-up cancel.  Exit status: the C status.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "handwritten.h"
#include "maglev.h"
#include "maglev_sim.h"

typedef int (*sim_fn)(int, int, const double *, const double *, const double *, const double *,
                      const double *, double, long, long, double, double *, double *, double *,
                      double *, double *, long *, double *);

static const double PLANT[MAGLEV_NPLANT] = MAGLEV_DEFAULT_plant;
static const double NESTED[MAGLEV_NNESTED] = MAGLEV_DEFAULT_nested;
static const double SLIDING[MAGLEV_NSLIDING] = MAGLEV_DEFAULT_sliding;
static const double SINE[MAGLEV_NSINE] = MAGLEV_DEFAULT_sine;
static const double BEZIER[MAGLEV_NBEZIER] = MAGLEV_DEFAULT_bezier;

volatile double sink;

int main(int argc, char **argv)
{
  const double x0[MAGLEV_NX] = {0.4, 0.0, 6.5};
  double plant_ctrl[MAGLEV_NPLANT];
  double m[MAGLEV_NMETRICS];
  double *t, *x, *u, *xr, *e;
  sim_fn sim;
  int nested, sine, status, i;
  long n, rows = 0;
  if (argc < 5 || argc > 6) {
    fprintf(stderr, "usage: %s gen|hw|lean nested|sliding sine|bezier N [nominal|mismatch|mismatch_l]\n",
            argv[0]);
    return 2;
  }
  sim = strcmp(argv[1], "gen") == 0    ? maglev_simulate
        : strcmp(argv[1], "lean") == 0 ? hw_simulate_lean
                                       : hw_simulate;
  nested = strcmp(argv[2], "nested") == 0;
  sine = strcmp(argv[3], "sine") == 0;
  n = atol(argv[4]);
  for (i = 0; i < MAGLEV_NPLANT; ++i) {
    plant_ctrl[i] = PLANT[i];
  }
  if (argc == 6 && strncmp(argv[5], "mismatch", 8) == 0) {
    plant_ctrl[3] *= 1.1; /* m */
  }
  if (argc == 6 && strcmp(argv[5], "mismatch_l") == 0) {
    plant_ctrl[6] *= 1.0 + 1e-9; /* L */
  }
  t = malloc(sizeof(double) * (size_t)(n + 1));
  x = malloc(sizeof(double) * MAGLEV_NX * (size_t)(n + 1));
  u = malloc(sizeof(double) * (size_t)(n + 1));
  xr = malloc(sizeof(double) * (size_t)(n + 1));
  e = malloc(sizeof(double) * (size_t)(n + 1));
  if (!t || !x || !u || !xr || !e) {
    return 2;
  }
  status = sim(nested ? MAGLEV_CTRL_NESTED : MAGLEV_CTRL_SLIDING,
               sine ? MAGLEV_REF_SINE : MAGLEV_REF_BEZIER, x0, PLANT, plant_ctrl,
               nested ? NESTED : SLIDING, sine ? SINE : BEZIER, 1e-3, n, 0, MAGLEV_NO_LIMIT, t, x,
               u, xr, e,
               &rows, m);
  sink = rows > 0 ? x[MAGLEV_NX * rows - MAGLEV_NX] : 0.0;
  free(t);
  free(x);
  free(u);
  free(xr);
  free(e);
  return status;
}

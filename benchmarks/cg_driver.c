/* Driver for instruction counts under valgrind --tool=callgrind (see benchmarks/run.py).
 *
 *   cg_driver IMPL MODE CONTROLLER N
 *     IMPL        gen (generated maglev.c + maglev_sim.c) | hw (benchmarks/handwritten.c)
 *                 | wi (wi_simulate of benchmarks/whatif.c; needs -DCG_WHATIF)
 *     MODE        sim  : one closed-loop run of N RK4 steps (sine experiment, logs on)
 *                 ctrl : N controller evaluations (maglev_nested / hw_nested, ...)
 *                 none : the ctrl loop without the call (loop overhead baseline)
 *     CONTROLLER  nested | sliding
 * Per-unit counts are differences of two runs (e.g. sim N=10000 minus sim N=0), so
 * process start-up, dynamic linking and set-up cancel.  Exit status: the C status.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "handwritten.h"
#include "maglev.h"
#include "maglev_sim.h"

#ifdef CG_WHATIF
int wi_simulate(int controller, int reference, const double *x0, const double *plant_sim,
                const double *plant_ctrl, const double *gains, const double *refp, double dt,
                long n_steps, long hold, double u_max, double *t_log, double *x_log,
                double *u_log, double *xref_log, double *energy_log, long *n_rows,
                double *metrics);
#endif

typedef int (*sim_fn)(int, int, const double *, const double *, const double *, const double *,
                      const double *, double, long, long, double, double *, double *, double *,
                      double *, double *, long *, double *);
typedef int (*ctrl_fn)(const double *, const double *, const double *, const double *, double *);

static const double PLANT[8] = {9.9081e-6, 0.01, 0.2, 0.6, 9.81, 0.009, 0.2703, 4.5};
static const double NESTED[4] = {1.0, 3.0, 1.5, 1.0};
static const double SLIDING[3] = {20.0, 36.0, 24.0};
static const double SINE[3] = {0.4, 0.1, 0.7853981633974483};

volatile double sink;

int main(int argc, char **argv)
{
  int gen, nested, status = 0;
  sim_fn sim = hw_simulate;
  long n, i;
  if (argc != 5) {
    fprintf(stderr, "usage: %s gen|hw sim|ctrl|none nested|sliding N\n", argv[0]);
    return 2;
  }
  gen = strcmp(argv[1], "gen") == 0;
  if (gen) {
    sim = maglev_simulate;
  }
#ifdef CG_WHATIF
  if (strcmp(argv[1], "wi") == 0) {
    sim = wi_simulate;
  }
#endif
  nested = strcmp(argv[3], "nested") == 0;
  n = atol(argv[4]);
  if (strcmp(argv[2], "sim") == 0) {
    /* x0 = (0.4, 0, equilibrium current at 0.4 rad) */
    const double a1 = PLANT[0] / (PLANT[1] * PLANT[2] * PLANT[2]);
    const double a2 = PLANT[3] * PLANT[4] * PLANT[5] / PLANT[1];
    const double x0[3] = {0.4, 0.0, fabs(sin(0.4)) * sqrt(a2 * cos(0.4) / a1)};
    const double *g = nested ? NESTED : SLIDING;
    const int c = nested ? MAGLEV_CTRL_NESTED : MAGLEV_CTRL_SLIDING;
    double *t = malloc(sizeof(double) * (size_t)(n + 1));
    double *x = malloc(sizeof(double) * 3 * (size_t)(n + 1));
    double *u = malloc(sizeof(double) * (size_t)(n + 1));
    double *xr = malloc(sizeof(double) * (size_t)(n + 1));
    double *e = malloc(sizeof(double) * (size_t)(n + 1));
    double m[MAGLEV_NMETRICS];
    long rows = 0;
    if (!t || !x || !u || !xr || !e) {
      return 2;
    }
    status = sim(c, MAGLEV_REF_SINE, x0, PLANT, PLANT, g, SINE, 1e-3, n, 0, 0.0, t, x, u, xr, e,
                 &rows, m);
    sink = x[3 * rows - 3];
    free(t);
    free(x);
    free(u);
    free(xr);
    free(e);
  } else {
    const int call = strcmp(argv[2], "ctrl") == 0;
    const ctrl_fn f = gen ? (nested ? maglev_nested : maglev_sliding)
                          : (nested ? hw_nested : hw_sliding);
    const double *g = nested ? NESTED : SLIDING;
    double x[3] = {0.4, 0.0, 5.4654608507702630}, r[4] = {0.4, 0.0785, 0.0, -0.0484};
    double out = 0.0;
    for (i = 0; i < n; ++i) {
      /* states varying along a small grid around the equilibrium at 0.4 rad */
      x[0] = 0.4 + 1e-3 * (double)(i & 63);
      x[1] = 1e-2 * (double)((i >> 6) & 7) - 0.035;
      if (call) {
        status |= f(x, r, PLANT, g, &out);
        sink = out;
      } else {
        sink = x[0] + x[1];
      }
    }
  }
  return status;
}

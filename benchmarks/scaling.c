/* 2-thread scaling of maglev_simulate_batch against the machine's own (benchmarks/run.py).
 *
 *   scaling N_SIMS REPS
 *
 * Each rep runs, back to back: the batch of N_SIMS runs of 1 s (nested, sine, x1(0)
 * varied, as run.py's batch) on one thread, then split in two halves on two threads; then
 * a pure-arithmetic loop (8 independent multiply-add chains, no memory traffic) the same
 * way.  A rep's efficiency is t(1 thread) / (2 t(2 threads)) of the same work; its two
 * runs are seconds apart, so a change of the VM's speed between reps cancels in the
 * ratio.  Printed: one line per workload, "name median min max" of the reps' efficiencies,
 * and the median sims/s on one and two threads.  Exit status 1 (and a line on stderr) if
 * a run of the batch did not complete, 2 on bad arguments, else 0.
 */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "maglev.h"
#include "maglev_sim.h"

static const double PLANT[MAGLEV_NPLANT] = MAGLEV_DEFAULT_plant;
static const double NESTED[MAGLEV_NNESTED] = MAGLEV_DEFAULT_nested;
static const double SINE[MAGLEV_NSINE] = MAGLEV_DEFAULT_sine;

typedef struct {
  long a, b;
  const double *x0, *plant, *gains, *refp;
  double *metrics;
  int *status;
} Slice;

static void *run_batch(void *p)
{
  Slice *s = p;
  (void)maglev_simulate_batch(s->b - s->a, MAGLEV_CTRL_NESTED, MAGLEV_REF_SINE,
                              s->x0 + MAGLEV_NX * s->a, s->plant + MAGLEV_NPLANT * s->a,
                              s->plant + MAGLEV_NPLANT * s->a, s->gains + MAGLEV_NNESTED * s->a,
                              s->refp + MAGLEV_NSINE * s->a, 1e-3, 1000, 0, MAGLEV_NO_LIMIT,
                              s->metrics + MAGLEV_NMETRICS * s->a, s->status + s->a);
  return NULL;
}

static volatile double sink;

static void *run_spin(void *p)
{
  const Slice *s = p;
  double a[8] = {1, 2, 3, 4, 5, 6, 7, 8};
  long i;
  int k;
  for (i = 0; i < (s->b - s->a) * 50000L; ++i) {
    for (k = 0; k < 8; ++k) {
      a[k] = a[k] * 0.9999999 + 1e-9;
    }
  }
  sink = a[0] + a[1] + a[2] + a[3] + a[4] + a[5] + a[6] + a[7];
  return NULL;
}

static double now(void)
{
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* seconds of fn on [0, n) on one thread (two == 0) or on two halves on two threads */
static double timed(void *(*fn)(void *), Slice base, long n, int two)
{
  Slice all = base, h1 = base, h2 = base;
  pthread_t ta, tb;
  double t0;
  all.a = 0;
  all.b = n;
  h1.a = 0;
  h1.b = n / 2;
  h2.a = n / 2;
  h2.b = n;
  t0 = now();
  if (two == 0) {
    fn(&all);
  } else {
    pthread_create(&ta, NULL, fn, &h1);
    pthread_create(&tb, NULL, fn, &h2);
    pthread_join(ta, NULL);
    pthread_join(tb, NULL);
  }
  return now() - t0;
}

static int cmp(const void *a, const void *b)
{
  const double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static void report(const char *name, double *eff, double *t1, double *t2, int reps, long n)
{
  qsort(eff, (size_t)reps, sizeof(double), cmp);
  qsort(t1, (size_t)reps, sizeof(double), cmp);
  qsort(t2, (size_t)reps, sizeof(double), cmp);
  printf("%s %.4f %.4f %.4f %.1f %.1f\n", name, eff[reps / 2], eff[0], eff[reps - 1],
         (double)n / t1[reps / 2], (double)n / t2[reps / 2]);
}

int main(int argc, char **argv)
{
  long n, i;
  int reps, r, k;
  double *x0, *plant, *gains, *refp, *metrics, *e[2], *t1[2], *t2[2];
  int *status;
  Slice base;
  if (argc != 3 || (n = atol(argv[1])) < 2 || (reps = atoi(argv[2])) < 1 || reps > 1000) {
    fprintf(stderr, "usage: %s N_SIMS REPS\n", argv[0]);
    return 2;
  }
  x0 = malloc(sizeof(double) * MAGLEV_NX * (size_t)n);
  plant = malloc(sizeof(double) * MAGLEV_NPLANT * (size_t)n);
  gains = malloc(sizeof(double) * MAGLEV_NNESTED * (size_t)n);
  refp = malloc(sizeof(double) * MAGLEV_NSINE * (size_t)n);
  metrics = malloc(sizeof(double) * MAGLEV_NMETRICS * (size_t)n);
  status = malloc(sizeof(int) * (size_t)n);
  for (k = 0; k < 2; ++k) {
    e[k] = malloc(sizeof(double) * (size_t)reps);
    t1[k] = malloc(sizeof(double) * (size_t)reps);
    t2[k] = malloc(sizeof(double) * (size_t)reps);
  }
  for (i = 0; i < n; ++i) {
    x0[MAGLEV_NX * i] = 0.4 + 0.04 * ((double)(i * 37 % 101) / 100.0 - 0.5);
    x0[MAGLEV_NX * i + 1] = 0.0;
    x0[MAGLEV_NX * i + 2] = 6.5;
    for (k = 0; k < MAGLEV_NPLANT; ++k) plant[MAGLEV_NPLANT * i + k] = PLANT[k];
    for (k = 0; k < MAGLEV_NNESTED; ++k) gains[MAGLEV_NNESTED * i + k] = NESTED[k];
    for (k = 0; k < MAGLEV_NSINE; ++k) refp[MAGLEV_NSINE * i + k] = SINE[k];
  }
  base.x0 = x0;
  base.plant = plant;
  base.gains = gains;
  base.refp = refp;
  base.metrics = metrics;
  base.status = status;
  (void)timed(run_batch, base, n, 0); /* warm-up; every run must complete */
  for (i = 0; i < n; ++i) {
    if (status[i] != MAGLEV_OK) {
      fprintf(stderr, "run %ld: status %d\n", i, status[i]);
      return 1;
    }
  }
  for (r = 0; r < reps; ++r) {
    for (k = 0; k < 2; ++k) {
      void *(*fn)(void *) = k == 0 ? run_batch : run_spin;
      t1[k][r] = timed(fn, base, n, 0);
      t2[k][r] = timed(fn, base, n, 1);
      e[k][r] = t1[k][r] / (2.0 * t2[k][r]);
    }
  }
  report("batch", e[0], t1[0], t2[0], reps, n);
  report("spin", e[1], t1[1], t2[1], reps, n);
  return 0;
}

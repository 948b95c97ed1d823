/* The runners of the step API's processor-in-the-loop; see pil_step.h.  The same file
 * runs on the target (pil_step_main.c) and natively (pil_step_host.c). */
#include "pil_step.h"

#include <string.h>

volatile int pil_libm_quiet;

/* the old call sequence at an accepted sample: the checked law on the state the step
 * used, and (sine) the checked reference at t = k Ts */
static void old_sequence(const pil_case_t *cs, const pil_plant_t *pl, pil_sample_t *smp)
{
  float xa[PIL_NXP + 2];
  float r[PIL_NR];
  float u = 0.0f;
  smp->checked_ticks = 0u;
  smp->old_ref_ticks = 0u;
  pil_libm_quiet = 1;
  if ((smp->status == 0) && (cs->state(xa) == 0)) {
    (void)cs->checked(xa, smp->r, &u, &smp->checked_ticks);
    if (smp->scen == 0) {
      (void)pl->ref_sine((uint32_t)smp->k, r, &smp->old_ref_ticks);
    }
  }
  pil_libm_quiet = 0;
}

int pil_step_loop(int c, int scen, pil_emit_init_fn on_init, pil_emit_sample_fn on_sample)
{
  const pil_case_t *cs = &pil_cases[c];
  const pil_plant_t *pl = &pil_plants[cs->plant];
  double x[PIL_NXP];
  double xn[PIL_NXP];
  pil_sample_t smp;
  long k;
  int i;
  int s = cs->init();
  if ((s == 0) && (scen == 0)) {
    s = pl->osc_init();
  }
  on_init(c, scen, s);
  for (i = 0; i < pl->nx; ++i) {
    x[i] = pl->x0[scen][i];
  }
  memset(&smp, 0, sizeof smp);
  smp.c = c;
  smp.scen = scen;
  for (k = 0; (k < pl->steps[scen]) && (s == 0); ++k) {
    smp.k = k;
    smp.u = 0.0f;
    smp.step_ticks = 0u;
    s = (scen == 0) ? pl->osc_next(smp.r, &smp.ref_ticks)
                    : pl->bezier((uint32_t)k, smp.r, &smp.ref_ticks);
    for (i = 0; i < PIL_NY; ++i) {
      smp.y[i] = (float)x[pl->meas[i]];
    }
    if (s == 0) {
      s = cs->step(smp.y, smp.r, &smp.u, &smp.step_ticks);
    }
    smp.status = s;
    old_sequence(cs, pl, &smp);
    on_sample(&smp);
    if (s == 0) {
      s = pl->advance(x, (double)smp.u, xn);
      for (i = 0; i < pl->nx; ++i) {
        x[i] = xn[i];
      }
      if (s != 0) {
        s = 100 + s; /* the plant's status, told apart from the step's */
      }
    }
  }
  return s;
}

static void tally(pil_grid_stats_t *g, int s, uint32_t t, long idx)
{
  if ((s < 0) || (s > 15)) {
    s = 15;
  }
  g->count[s] += 1;
  g->sum[s] += t;
  if (t > g->max[s]) {
    g->max[s] = t;
    g->argmax[s] = idx;
  }
}

static void grid_point(const pil_case_t *cs, const float *x, const float *r, float z,
                       pil_grid_stats_t *g, pil_grid_stats_t *gc, long idx)
{
  const pil_plant_t *pl = &pil_plants[cs->plant];
  float y[PIL_NY];
  float xa[PIL_NXP + 2];
  float u = 0.0f;
  uint32_t t = 0u;
  int i;
  for (i = 0; i < PIL_NY; ++i) {
    y[i] = x[pl->meas[i]];
  }
  for (i = 0; i < pl->nx; ++i) {
    xa[i] = x[i];
  }
  xa[pl->nx] = z;
  xa[pl->nx + 1] = z;
  cs->set(x, z);
  tally(g, cs->step(y, r, &u, &t), t, idx);
  t = 0u;
  tally(gc, cs->checked(xa, r, &u, &t), t, idx);
}

int pil_step_grid(int c, pil_grid_stats_t *g, pil_grid_stats_t *gc)
{
  const pil_case_t *cs = &pil_cases[c];
  const pil_plant_t *pl = &pil_plants[cs->plant];
  long ix;
  long ir;
  int iz;
  int s = cs->init();
  memset(g, 0, sizeof *g);
  memset(gc, 0, sizeof *gc);
  for (ix = 0; (ix < pl->n_grid_x) && (s == 0); ++ix) {
    for (ir = 0; ir < pl->n_grid_r; ++ir) {
      for (iz = 0; iz < pil_n_grid_z; ++iz) {
        grid_point(cs, &pl->grid_x[pl->nx * ix], &pl->grid_r[PIL_NR * ir], pil_grid_z[iz], g,
                   gc, (ix * pl->n_grid_r + ir) * pil_n_grid_z + iz);
      }
    }
  }
  return s;
}

#define SENTINEL (-7777.0f)
#define CTX_MAX 1024u

int pil_step_bad(int c, long j, uint32_t *ticks, int *u_untouched, int *ctx_same)
{
  const pil_case_t *cs = &pil_cases[c];
  const pil_plant_t *pl = &pil_plants[cs->plant];
  static unsigned char before[CTX_MAX];
  unsigned long n = 0u;
  const void *ctx;
  float u = 0.0f;
  uint32_t t = 0u;
  int s = cs->init();
  if (s == 0) { /* a started context: one good sample first (the grid's first reference) */
    float y[PIL_NY];
    int i;
    for (i = 0; i < PIL_NY; ++i) {
      y[i] = (float)pl->x0[0][pl->meas[i]];
    }
    s = cs->step(y, pl->grid_r, &u, &t);
  }
  if (s != 0) {
    return -1;
  }
  ctx = cs->ctx(&n);
  if (n > CTX_MAX) {
    return -2;
  }
  memcpy(before, ctx, n);
  u = SENTINEL;
  s = cs->step(&pl->bad_y[PIL_NY * j], &pl->bad_r[PIL_NR * j], &u, &t);
  *ticks = t;
  *u_untouched = (u == SENTINEL) ? 1 : 0;
  *ctx_same = (memcmp(before, cs->ctx(&n), n) == 0) ? 1 : 0;
  return s;
}

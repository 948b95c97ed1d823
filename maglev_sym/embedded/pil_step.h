/* Closed-loop processor-in-the-loop of the firmware step API (issue 25 item 3): the
 * tables that maglev_sym.embedded.pil_step_cases writes into pil_step_cases.c (one case
 * per plant and controller of the registries, the float step, the double plant), and the
 * runners shared by the firmware (pil_step_main.c) and its host twin (pil_step_host.c).
 * Test code, not part of the generated library. */
#ifndef MAGLEV_PIL_STEP_H
#define MAGLEV_PIL_STEP_H

#include <stdint.h>

/* SysTick's current value (a 24-bit down counter on the processor clock); 0 on the host */
#if defined(__arm__)
#define PIL_CLOCK() (*(volatile const uint32_t *)0xE000E018u)
#else
#define PIL_CLOCK() 0u
#endif
#define PIL_TICKS(t0, t1) (((t0) - (t1)) & 0xFFFFFFu)

#define PIL_NY 2   /* measurements per sample */
#define PIL_NR 4   /* reference and its derivatives, at most */
#define PIL_NXP 4  /* plant states, at most */
#define PIL_SCEN 2 /* scenarios: 0 sine (oscillator), 1 Bezier (ref_bezier_ticks) */

/* one plant: its double model (RK4 advance), its references, the test inputs */
typedef struct {
  const char *name;
  int nx;
  int meas[PIL_NY];                     /* state index of each measurement */
  int (*advance)(const double *x, double u, double *x_next); /* Ts in n_sub RK4 steps */
  int (*osc_init)(void);                /* the sine oscillator at tick 0 */
  int (*osc_next)(float *ref, uint32_t *ticks);
  int (*bezier)(uint32_t k, float *ref, uint32_t *ticks); /* ref_bezier_ticks at k Ts */
  int (*ref_sine)(uint32_t k, float *ref, uint32_t *ticks); /* checked ref_sine at t = k Ts */
  const double *x0[PIL_SCEN];           /* initial state of each scenario */
  long steps[PIL_SCEN];                 /* samples of each scenario */
  const float *grid_x;                  /* grid states (nx each), range and corners */
  long n_grid_x;
  const float *grid_r;                  /* grid references (PIL_NR each) */
  long n_grid_r;
  const float *bad_y;                   /* out-of-range / non-finite samples */
  const float *bad_r;
  long n_bad;
} pil_plant_t;

/* one controller of one plant: the float step API through uniform wrappers */
typedef struct {
  int plant;
  const char *controller;
  int (*init)(void);                    /* init with the case's plant, gains, limits, Ts */
  int (*step)(const float *y, const float *ref, float *u, uint32_t *ticks);
  void (*set)(const float *x, float z); /* observer estimate and integral state (grid) */
  int (*state)(float *xa);              /* the state the last step used, then z */
  /* the checked API's law on (x, z): the old call sequence's controller */
  int (*checked)(const float *xa, const float *ref, float *u, uint32_t *ticks);
  const void *(*ctx)(unsigned long *size); /* the context's bytes */
} pil_case_t;

extern const pil_plant_t pil_plants[];
extern const pil_case_t pil_cases[];
extern const int pil_n_plants;
extern const int pil_n_cases;
extern const float pil_grid_z[];
extern const int pil_n_grid_z;

/* one sample of a closed loop */
typedef struct {
  int c, scen;
  long k;
  int status;
  float u, y[PIL_NY], r[PIL_NR];
  uint32_t step_ticks, ref_ticks;
  uint32_t checked_ticks, old_ref_ticks; /* the old sequence at this sample (0: not run) */
} pil_sample_t;

/* nonzero while the old call sequence runs: the trace build does not log its libm calls
 * (the host's replay does not make them) */
extern volatile int pil_libm_quiet;

typedef void (*pil_emit_init_fn)(int c, int scen, int status);
typedef void (*pil_emit_sample_fn)(const pil_sample_t *s);

/* case c, scenario scen: init, then the closed loop (reference, measurements rounded to
 * float, step, plant advanced by Ts with u held); stops at the first status other than 0.
 * Returns that status (0: every sample). */
int pil_step_loop(int c, int scen, pil_emit_init_fn on_init, pil_emit_sample_fn on_sample);

/* worst case over the grid: per status, the count, the sum and the largest of the ticks
 * and the grid index of the largest; g of the step, gc of the checked law at the same
 * state (x, z) and reference */
typedef struct {
  long count[16];
  uint64_t sum[16];
  uint32_t max[16];
  long argmax[16];
} pil_grid_stats_t;
int pil_step_grid(int c, pil_grid_stats_t *g, pil_grid_stats_t *gc);

/* refused sample j of case c's plant from a started context: status, ticks, u untouched,
 * context unchanged */
int pil_step_bad(int c, long j, uint32_t *ticks, int *u_untouched, int *ctx_same);

#endif /* MAGLEV_PIL_STEP_H */

/* Firmware of the step API's processor-in-the-loop (maglev_sym.embedded.pil_step): every
 * case of pil_step_cases.c in closed loop over both scenarios, the grid and the refused
 * samples; every value printed as hex bits through semihosting, the instructions of each
 * call as SysTick ticks (QEMU -icount: the virtual clock advances 2^shift ns per
 * instruction; SysTick counts the 25 MHz processor clock).
 *
 *   C <n> <ticks>                       calibration: a loop of n two-instruction
 *                                       iterations (n = 0: the empty bracket)
 *   I <case> <scen> <status> [recs]     init of a closed loop
 *   U <case> <scen> <k> <status> <u> <y0> <y1> <r0> <r1> <r2> <r3> <step ticks> <ref ticks>
 *   R <case> <scen> <status>            end of a closed loop
 *     <checked ticks> <old ref ticks> [recs]  one sample (the last two: the old call
 *                                       sequence, pil_step_loop.c; 0 where not run)
 *   G <case> <status> <count> <sum> <max> <argmax>   grid, per status of the step
 *   K <case> <status> <count> <sum> <max> <argmax>   grid, the checked law
 *   O <case> <j> <status> <ticks> <u untouched> <ctx unchanged>   refused sample j
 *
 * recs: the float libm calls since the previous line, "<kind> <arg> <result>" (kind s
 * sinf, c cosf, e expf), logged by pil_step_libm.c in the trace build only. */
#include <stdint.h>
#include <string.h>

#include "pil_step.h"
#include "semihost.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

#define LM_MAX 16 /* a line holds about 19 records */
static struct {
  char kind;
  uint32_t arg, res;
} lm[LM_MAX];
static int n_lm;

/* called by the libm wrappers of the trace build */
void pil_libm_log(char kind, uint32_t arg, uint32_t res);
void pil_libm_log(char kind, uint32_t arg, uint32_t res)
{
  if (pil_libm_quiet != 0) {
    return;
  }
  if (n_lm < LM_MAX) {
    lm[n_lm].kind = kind;
    lm[n_lm].arg = arg;
    lm[n_lm].res = res;
  }
  n_lm += 1;
}

static void flush_with_libm(void)
{
  int i;
  char k[3] = {' ', '?', '\0'};
  for (i = 0; (i < n_lm) && (i < LM_MAX); ++i) {
    k[1] = lm[i].kind;
    sh_text(k);
    sh_hex32(lm[i].arg);
    sh_hex32(lm[i].res);
  }
  if (n_lm > LM_MAX) {
    sh_text(" overflow");
  }
  n_lm = 0;
  sh_flush();
}

static uint32_t bits32(float v)
{
  uint32_t b;
  memcpy(&b, &v, sizeof b);
  return b;
}

static void on_init(int c, int scen, int status)
{
  sh_text("I");
  sh_dec(c);
  sh_dec(scen);
  sh_dec(status);
  flush_with_libm();
}

static void on_sample(const pil_sample_t *s)
{
  int i;
  sh_text("U");
  sh_dec(s->c);
  sh_dec(s->scen);
  sh_dec(s->k);
  sh_dec(s->status);
  sh_hex32(bits32(s->u));
  for (i = 0; i < PIL_NY; ++i) {
    sh_hex32(bits32(s->y[i]));
  }
  for (i = 0; i < PIL_NR; ++i) {
    sh_hex32(bits32(s->r[i]));
  }
  sh_dec((long)s->step_ticks);
  sh_dec((long)s->ref_ticks);
  sh_dec((long)s->checked_ticks);
  sh_dec((long)s->old_ref_ticks);
  flush_with_libm();
}

/* n iterations of two instructions (subs, bne): the counter's known load */
static void __attribute__((noinline)) spin(uint32_t n)
{
  __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n)::"cc");
}

static void calibrate(void)
{
  static const uint32_t ns[] = {0u, 1u, 10u, 100u, 1000u, 10000u};
  unsigned int i;
  for (i = 0; i < sizeof ns / sizeof ns[0]; ++i) {
    uint32_t t0;
    uint32_t t1;
    if (ns[i] == 0u) {
      t0 = PIL_CLOCK();
      t1 = PIL_CLOCK();
    } else {
      t0 = PIL_CLOCK();
      spin(ns[i]);
      t1 = PIL_CLOCK();
    }
    sh_text("C");
    sh_dec((long)ns[i]);
    sh_dec((long)PIL_TICKS(t0, t1));
    sh_flush();
  }
}

static void print_grid(const char *tag, int c, const pil_grid_stats_t *g)
{
  int s;
  for (s = 0; s < 16; ++s) {
    if (g->count[s] > 0) {
      sh_text(tag);
      sh_dec(c);
      sh_dec(s);
      sh_dec(g->count[s]);
      sh_hex64(g->sum[s]);
      sh_dec((long)g->max[s]);
      sh_dec(g->argmax[s]);
      sh_flush();
    }
  }
}

static void grid_and_bad(int c)
{
  const pil_plant_t *pl = &pil_plants[pil_cases[c].plant];
  static pil_grid_stats_t g;
  static pil_grid_stats_t gc;
  long j;
  int s;
  (void)pil_step_grid(c, &g, &gc);
  print_grid("G", c, &g);
  print_grid("K", c, &gc);
  for (j = 0; j < pl->n_bad; ++j) {
    uint32_t t = 0u;
    int untouched = 0;
    int same = 0;
    s = pil_step_bad(c, j, &t, &untouched, &same);
    sh_text("O");
    sh_dec(c);
    sh_dec(j);
    sh_dec(s);
    sh_dec((long)t);
    sh_dec(untouched);
    sh_dec(same);
    sh_flush();
  }
}

int main(void)
{
  int c;
  int scen;
  SYST_RVR = 0xFFFFFFu; /* free-running over the 24 bits */
  SYST_CVR = 0u;
  SYST_CSR = 5u; /* enabled, processor clock, no interrupt */
  sh_puts("BEGIN step PIL\n");
  calibrate();
  for (c = 0; c < pil_n_cases; ++c) {
    for (scen = 0; scen < PIL_SCEN; ++scen) {
      int s;
      n_lm = 0; /* the grid's and refused samples' calls are not replayed */
      s = pil_step_loop(c, scen, on_init, on_sample);
      sh_text("R");
      sh_dec(c);
      sh_dec(scen);
      sh_dec(s);
      sh_flush();
    }
    grid_and_bad(c);
  }
  sh_puts("END\n");
  return 0;
}

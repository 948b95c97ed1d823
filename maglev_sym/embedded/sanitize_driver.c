/* Sanitizer test driver: calls every generated function of both variants (double
 * maglev_*, float maglevf_*; the list is the X-macro MAGLEV_FOR_EACH_FUNCTION, the
 * nominal point MAGLEV_DEFAULT_<kind>, the error cases come from harness_cases.h,
 * written from the declarations by maglev_sym.embedded.cases) directly from C, on valid inputs and on every error
 * path (NULL, NaN, inf, invalid parameters, singular states, zero current, no
 * real current, extreme finite values, pseudo-random inputs, batch entry points;
 * for the fused RK4 stages also an invalid controller model plant_ctrl, p from
 * plant_ctrl, the voltage limit |u| <= umax and u = the controller's clipped u),
 * with exact-size heap copies of every argument. Built with
 *   -fsanitize=address,undefined -fno-sanitize-recover=all
 * by `python -m maglev_sym.embedded sanitize`; any sanitizer report aborts.
 * Exit status 0 iff every API contract check passed. Test code. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"
#include "harness_cases.h" /* written by maglev_sym.embedded.cases into the build folder */

#define NFN HARNESS_NF
#define MAXARG HARNESS_MAXARG
#define MAXLEN HARNESS_MAXLEN
#define MAXOUT HARNESS_MAXOUT
#define N_RANDOM 4000
#define SENTINEL (-12345.0)

/* one row per function of the X-macro (both precisions): kinds, lengths, nominal values */
struct desc {
  const char *name;
  int fn; /* HN_<name> */
  int nin;
  int nout;
  const char *kind[MAXARG];
  int len[MAXARG];
  double nom[MAXARG][MAXLEN]; /* MAGLEV_DEFAULT_<kind> */
};
#define DESC_ROW(name, na, no, k0, k1, k2, k3, k4, k5)                                     \
  {#name, HN_##name, na, no, {#k0, #k1, #k2, #k3, #k4, #k5},                               \
   {MAGLEV_LEN_##k0, MAGLEV_LEN_##k1, MAGLEV_LEN_##k2, MAGLEV_LEN_##k3, MAGLEV_LEN_##k4,   \
    MAGLEV_LEN_##k5},                                                                      \
   {MAGLEV_DEFAULT_##k0, MAGLEV_DEFAULT_##k1, MAGLEV_DEFAULT_##k2, MAGLEV_DEFAULT_##k3,    \
    MAGLEV_DEFAULT_##k4, MAGLEV_DEFAULT_##k5}},
static const struct desc fns[NFN] = {MAGLEV_FOR_EACH_FUNCTION(DESC_ROW)};

static const struct desc *find_fn(const char *name)
{
  int f;
  for (f = 0; f < NFN; ++f) {
    if (strcmp(fns[f].name, name) == 0) {
      return &fns[f];
    }
  }
  return NULL;
}

static long n_calls, n_fail;
static unsigned long long rng_state = 20261213ull;

static void fail(const char *prec, const char *fn, const char *what, const char *msg, int s)
{
  if (n_fail < 50) {
    fprintf(stderr, "FAIL %s %s (%s): %s [status %d]\n", prec, fn, what, msg, s);
  }
  ++n_fail;
}

static void *xmalloc(size_t n)
{
  void *p = malloc(n == 0 ? 1 : n);
  if (p == NULL) {
    fprintf(stderr, "out of memory\n");
    exit(2);
  }
  return p;
}

static double rnd(void)
{
  rng_state = rng_state * 6364136223846793005ull + 1442695040888963407ull;
  return (double)(rng_state >> 11) / 9007199254740992.0;
}

/* sign * 10^U(-40, 40), or a special value */
static double random_value(void)
{
  const double r = rnd();
  if (r < 0.05) {
    return 0.0;
  }
  if (r < 0.1) {
    return 3.14159265358979323846 * (double)(int)(rnd() * 8.0 - 4.0);
  }
  return (rnd() < 0.5 ? -1.0 : 1.0) * pow(10.0, rnd() * 80.0 - 40.0);
}

#define REAL double
#define API(name) maglev_##name
#define SFX(name) name##_d
#define PREC "double"
#define HUGE_FINITE 1.7976931348623157e308
#define TICK_DEFAULT MAGLEV_DEFAULT_tick
#include "sanitize_impl.h"
#undef REAL
#undef API
#undef SFX
#undef PREC
#undef HUGE_FINITE
#undef TICK_DEFAULT

#define REAL float
#define API(name) maglevf_##name
#define SFX(name) name##_f
#define PREC "float"
#define HUGE_FINITE 3.4028234663852886e38
#define TICK_DEFAULT MAGLEVF_DEFAULT_tick
#include "sanitize_impl.h"

int main(void)
{
  if (MAXLEN < HC_MAXLEN) {
    fprintf(stderr, "harness_cases.h has vectors longer than any argument\n");
    return 2;
  }
  run_all_d();
  run_all_f();
  run_ticks_d();
  run_ticks_f();
  printf("sanitize driver: %ld calls, %ld contract failures\n", n_calls, n_fail);
  return n_fail == 0 ? 0 : 1;
}

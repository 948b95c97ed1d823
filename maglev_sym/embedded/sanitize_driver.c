/* Sanitizer test driver: calls every generated function of both variants (double
 * maglev_*, float maglevf_*) directly from C, on valid inputs and on every error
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

#include "maglev.h"
#include "maglev_f32.h"

#define NFN 12
#define MAXARG 6
#define MAXLEN 8
#define N_RANDOM 4000
#define SENTINEL (-12345.0)
#define CHK_GAP 1
#define CHK_LOW_GAIN 2
#define CHK_DOMAIN 4
#define CHK_LIMIT 8 /* fused stage: last argument umax, last output u */

enum { K_X, K_U, K_F, K_T, K_REF, K_PLANT, K_NESTED, K_SLIDING, K_BEZIER, K_SINE, K_UMAX,
       NKIND };
static const int kind_len[NKIND] = {MAGLEV_NX, MAGLEV_NU, MAGLEV_NX, MAGLEV_NT, MAGLEV_NREF,
                                    MAGLEV_NPLANT, MAGLEV_NNESTED, MAGLEV_NSLIDING,
                                    MAGLEV_NBEZIER, MAGLEV_NSINE, MAGLEV_NU};
static const double kind_valid[NKIND][MAXLEN] = {
  {0.4, 0.1, 5.46},                                          /* x */
  {24.0},                                                    /* u */
  {0.4, 0.1, 1.0},                                           /* F */
  {1.5},                                                     /* t */
  {0.4, 0.05, -0.02, 0.01},                                  /* ref */
  {9.9081e-6, 0.01, 0.2, 0.6, 9.81, 0.009, 0.2703, 4.5},     /* plant */
  {1.0, 3.0, 1.5, 1.0},                                      /* nested */
  {20.0, 36.0, 24.0},                                        /* sliding */
  {-0.1, 0.4, 0.0, 7.0},                                     /* bezier */
  {0.4, 0.1, 0.7853981633974483},                            /* sine */
  {30.0},                                                    /* umax (limit inactive here) */
};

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
#include "sanitize_impl.h"
#undef REAL
#undef API
#undef SFX
#undef PREC
#undef HUGE_FINITE

#define REAL float
#define API(name) maglevf_##name
#define SFX(name) name##_f
#define PREC "float"
#define HUGE_FINITE 3.4028234663852886e38
#include "sanitize_impl.h"

int main(void)
{
  run_all_d();
  run_all_f();
  printf("sanitize driver: %ld calls, %ld contract failures\n", n_calls, n_fail);
  return n_fail == 0 ? 0 : 1;
}

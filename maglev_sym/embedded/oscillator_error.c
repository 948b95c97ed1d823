/* The error of the firmware's sine oscillator against the exact reference, over n samples.
 * Compiled on the host by maglev_sym/embedded/oscillator.py with -DFW_HEADER, -DT (double
 * or float), -DP(name) (the function prefix) and -DFW(name) (the type prefix); prints the
 * largest |error| of each derivative, the exact value in long double at t = k Ts with Ts
 * as the firmware's type holds it, and at t = k * 0.001 s exactly (the nominal period). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include FW_HEADER

int main(int argc, char **argv)
{
  const long n = (argc > 1) ? atol(argv[1]) : 1000000L;
  const T ts = (T)0.001;
  FW(sine_t) sine;
  FW(sine_osc_t) osc;
  FW(ref_t) ref;
  long double worst[4] = {0.0L, 0.0L, 0.0L, 0.0L};
  long double worst_nominal = 0.0L;
  long k;
  int s;
  sine.c = (T)0.4;
  sine.a = (T)0.1;
  sine.w = (T)0.7853981633974483; /* pi / 4, the paper's */
  s = P(fw_sine_osc_init)(&osc, &sine, ts);
  if (s != 0) {
    printf("init %d\n", s);
    return 1;
  }
  for (k = 0; k < n; ++k) {
    const long double w = (long double)sine.w;
    const long double a = (long double)sine.a;
    const long double t = (long double)k * (long double)ts;
    const long double ph = w * t;
    long double e[4];
    int i;
    s = P(fw_sine_osc_next)(&osc, &ref);
    if (s != 0) {
      printf("next %d at %ld\n", s, k);
      return 1;
    }
    e[0] = (long double)ref.d0 - ((long double)sine.c + a * sinl(ph));
    e[1] = (long double)ref.d1 - a * w * cosl(ph);
    e[2] = (long double)ref.d2 + a * w * w * sinl(ph);
    e[3] = (long double)ref.d3 + a * w * w * w * cosl(ph);
    for (i = 0; i < 4; ++i) {
      if (fabsl(e[i]) > worst[i]) {
        worst[i] = fabsl(e[i]);
      }
    }
    e[0] = (long double)ref.d0 - ((long double)sine.c + a * sinl(w * (long double)k * 0.001L));
    if (fabsl(e[0]) > worst_nominal) {
      worst_nominal = fabsl(e[0]);
    }
  }
  printf("%ld %.6Le %.6Le %.6Le %.6Le %.6Le\n", n, worst[0], worst[1], worst[2], worst[3],
         worst_nominal);
  return 0;
}

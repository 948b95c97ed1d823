/* libFuzzer harness: byte-decoded inputs of maglev_nested, maglev_flat_inverse and
 * their float twins. Built by `python -m maglev_sym.embedded fuzz` with
 *   clang -fsanitize=fuzzer,address,undefined
 * Data layout: byte 0 selects the function (mod 4); the rest is read as native
 * doubles (float variants: doubles converted with saturation, so that every
 * float is reachable without undefined conversions), zero-padded.
 * Checked on every input: status in [MAGLEV_OK, MAGLEV_ERR_NULL]; outputs untouched
 * on error; outputs finite on success. A violation calls abort().
 * Compiled with -DMAGLEV_FUZZ_REPLAY (no libFuzzer) it gets a main() that runs the
 * files named on the command line and prints how many reached each status. Test code. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "maglev.h"
#include "maglev_f32.h"

#define NV 19 /* nested: x 3 + ref 4 + plant 8 + gains 4 */
#define SENT (-7777.0)

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* per function (nested, flat_inverse, nestedf, flat_inversef) and status */
static long counts[4][8];

static float to_float(double v)
{
  if (v != v) {
    return (float)v;
  }
  if (v > 3.4028234663852886e38) {
    return 3.4028234663852886e38f;
  }
  if (v < -3.4028234663852886e38) {
    return -3.4028234663852886e38f;
  }
  return (float)v;
}

static void check(int s, const double *out, int n)
{
  int i;
  if (s < MAGLEV_OK || s > MAGLEV_ERR_NULL) {
    abort();
  }
  for (i = 0; i < n; ++i) {
    if (s != MAGLEV_OK && !(out[i] == SENT)) {
      abort(); /* written on error */
    }
    if (s == MAGLEV_OK && !isfinite(out[i])) {
      abort(); /* non-finite on success */
    }
  }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
  double v[NV], out[3];
  float vf[NV], outf[3];
  int which, i, s;
  memset(v, 0, sizeof v);
  if (size == 0) {
    return 0;
  }
  which = data[0] % 4;
  memcpy(v, data + 1, (size - 1 < sizeof v) ? size - 1 : sizeof v);
  for (i = 0; i < NV; ++i) {
    vf[i] = to_float(v[i]);
  }
  for (i = 0; i < 3; ++i) {
    out[i] = SENT;
    outf[i] = (float)SENT;
  }
  s = -1;
  switch (which) {
  case 0:
    s = maglev_nested(&v[0], &v[3], &v[7], &v[15], out);
    check(s, out, 1);
    break;
  case 1:
    s = maglev_flat_inverse(&v[0], &v[3], out);
    check(s, out, 3);
    break;
  case 2:
    s = maglevf_nested(&vf[0], &vf[3], &vf[7], &vf[15], outf);
    out[0] = (double)outf[0];
    check(s, out, 1);
    break;
  default:
    s = maglevf_flat_inverse(&vf[0], &vf[3], outf);
    for (i = 0; i < 3; ++i) {
      out[i] = (double)outf[i];
    }
    check(s, out, 3);
    break;
  }
  counts[which][s]++;
  return 0;
}

#ifdef MAGLEV_FUZZ_REPLAY
#include <stdio.h>

int main(int argc, char **argv)
{
  static uint8_t buf[4096];
  int k, w, st;
  for (k = 1; k < argc; ++k) {
    FILE *f = fopen(argv[k], "rb");
    size_t n;
    if (f == NULL) {
      continue;
    }
    n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    (void)LLVMFuzzerTestOneInput(buf, n);
  }
  for (w = 0; w < 4; ++w) {
    printf("function %d:", w);
    for (st = 0; st < 8; ++st) {
      printf(" %ld", counts[w][st]);
    }
    printf("\n");
  }
  return 0;
}
#endif

/* libFuzzer harness: byte-decoded inputs of maglev_nested, maglev_flat_inverse, the
 * fused RK4 stages maglev_stage_nested / maglev_stage_sliding and their float twins.
 * Built by `python -m maglev_sym.embedded fuzz` with
 *   clang -fsanitize=fuzzer,address,undefined
 * Data layout: byte 0 selects the function (mod NW); the rest is read as native
 * doubles (float variants: doubles converted with saturation, so that every
 * float is reachable without undefined conversions), zero-padded.
 * Checked on every input: status in [MAGLEV_OK, MAGLEV_ERR_NULL]; outputs untouched
 * on error; outputs finite on success; for the stages |u| <= umax on success when
 * umax > 0. A violation calls abort().
 * Compiled with -DMAGLEV_FUZZ_REPLAY (no libFuzzer) it gets a main() that runs the
 * files named on the command line and prints how many reached each status. Test code. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "maglev.h"
#include "maglev_f32.h"

#define NV 28 /* stage_nested: x 3 + ref 4 + plant 8 + plant_ctrl 8 + gains 4 + umax 1 */
#define NW 8  /* functions: see the switch */
#define SENT (-7777.0)

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* per function (nested, flat_inverse, nestedf, flat_inversef, stage_nested,
 * stage_sliding, stage_nestedf, stage_slidingf) and status */
static long counts[NW][8];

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

/* the fused stages' voltage limit */
static void check_limit(int s, double u, double umax)
{
  if (s == MAGLEV_OK && umax > 0.0 && !(fabs(u) <= umax)) {
    abort();
  }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
  double v[NV], out[4];
  float vf[NV], outf[4];
  int which, i, s;
  memset(v, 0, sizeof v);
  if (size == 0) {
    return 0;
  }
  which = data[0] % NW;
  memcpy(v, data + 1, (size - 1 < sizeof v) ? size - 1 : sizeof v);
  for (i = 0; i < NV; ++i) {
    vf[i] = to_float(v[i]);
  }
  for (i = 0; i < 4; ++i) {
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
  case 3:
    s = maglevf_flat_inverse(&vf[0], &vf[3], outf);
    for (i = 0; i < 3; ++i) {
      out[i] = (double)outf[i];
    }
    check(s, out, 3);
    break;
  /* stages: x v[0..2], ref v[3..6], plant v[7..14], plant_ctrl v[15..22], gains v[23..],
   * umax the last (v[27] nested, v[26] sliding) */
  case 4:
    s = maglev_stage_nested(&v[0], &v[3], &v[7], &v[15], &v[23], &v[27], out);
    check(s, out, 4);
    check_limit(s, out[3], v[27]);
    break;
  case 5:
    s = maglev_stage_sliding(&v[0], &v[3], &v[7], &v[15], &v[23], &v[26], out);
    check(s, out, 4);
    check_limit(s, out[3], v[26]);
    break;
  case 6:
  default:
    if (which == 6) {
      s = maglevf_stage_nested(&vf[0], &vf[3], &vf[7], &vf[15], &vf[23], &vf[27], outf);
    } else {
      s = maglevf_stage_sliding(&vf[0], &vf[3], &vf[7], &vf[15], &vf[23], &vf[26], outf);
    }
    for (i = 0; i < 4; ++i) {
      out[i] = (double)outf[i];
    }
    check(s, out, 4);
    check_limit(s, out[3], (double)vf[which == 6 ? 27 : 26]);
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
  for (w = 0; w < NW; ++w) {
    printf("function %d:", w);
    for (st = 0; st < 8; ++st) {
      printf(" %ld", counts[w][st]);
    }
    printf("\n");
  }
  return 0;
}
#endif

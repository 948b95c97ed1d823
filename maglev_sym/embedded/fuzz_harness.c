/* libFuzzer harness over the whole public C API: every function of generated/manifest.json
 * in both variants (maglev_* double, maglevf_* float) and their _batch forms.
 * Built by `python -m maglev_sym.embedded fuzz` with
 *   clang -fsanitize=fuzzer,address,undefined
 * Data layout:
 *   byte 0  function (mod NF, the manifest order, see FUNCS)
 *   byte 1  mode: bit 0 float variant, bit 1 _batch, bits 2-3 rows - 1 (batch: 1..4 rows),
 *           bits 4-6 == 7: pass NULL for one pointer argument chosen by the next byte
 *   then, for every input scalar (argument by argument, row-major within an argument),
 *   a tag byte: tag % 8 in 0..2 the nominal (valid) value of that slot, 3 the nominal
 *   value scaled by (b - 128) / 32 for the next byte b, 4..5 a special value chosen by
 *   the next byte (NaN, +-Inf, +-0, subnormals, huge, +-pi, the thresholds, float limits),
 *   6..7 the next 8 bytes as a native double. Missing bytes give the nominal value, so
 *   short inputs reach the success paths. The float variant gets the doubles converted
 *   with saturation (every float is reachable without undefined conversions).
 * Checked on every call: status in [MAGLEV_OK, MAGLEV_ERR_NULL]; outputs untouched
 * (sentinel) on a nonzero status; every output finite on status 0; nothing written past
 * the outputs (guard words); for the stages |u| <= umax on success when umax > 0; batch:
 * the return value is the number of nonzero statuses (-1 for status == NULL) and every
 * row agrees with the single-point call. A violation calls abort().
 * Compiled with -DMAGLEV_FUZZ_REPLAY (no libFuzzer) it gets a main() that runs the
 * files named on the command line and prints how many reached each status. Test code. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "maglev.h"
#include "maglev_f32.h"

#define NF 12                 /* public functions (manifest order) */
#define NW (4 * NF)           /* counted entries: function x {double, double batch, float, float batch} */
#define MAXROWS 4
#define MAXARG 6
#define MAXLEN 8
#define MAXOUT 11
#define GUARD 4
#define SENT (-7777.0)

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static long counts[NW][8];

typedef struct {
  int nin;             /* input arguments */
  int len[MAXARG];     /* length of each */
  const double *nom[MAXARG];
  int nout;
  int umax_arg;        /* index of umax (stages) or -1 */
} Fn;

static const double N_X[3] = {0.4, 0.1, 5.46};
static const double N_U[1] = {1.0};
static const double N_PLANT[8] = {9.9081e-6, 0.01, 0.2, 0.6, 9.81, 0.009, 0.2703, 4.5};
static const double N_F[3] = {0.4, 0.1, 1.0};
static const double N_T[1] = {0.5};
static const double N_BEZ[4] = {0.3, 0.5, 0.0, 1.0};
static const double N_SINE[3] = {0.4, 0.05, 1.0};
static const double N_REF[4] = {0.4, 0.05, -0.02, 0.01};
static const double N_GN[4] = {1.0, 3.0, 1.5, 1.0};
static const double N_GS[3] = {20.0, 36.0, 24.0};
static const double N_UMAX[1] = {20.0};

static const Fn FN[NF] = {
  {3, {3, 1, 8}, {N_X, N_U, N_PLANT}, 3, -1},                                   /* plant_rhs */
  {2, {3, 8}, {N_X, N_PLANT}, 3, -1},                                           /* flat_map */
  {2, {3, 8}, {N_F, N_PLANT}, 3, -1},                                           /* flat_inverse */
  {2, {3, 8}, {N_X, N_PLANT}, 2, -1},                                           /* h_p */
  {2, {1, 4}, {N_T, N_BEZ}, 4, -1},                                             /* ref_bezier */
  {2, {1, 3}, {N_T, N_SINE}, 4, -1},                                            /* ref_sine */
  {4, {3, 4, 8, 4}, {N_X, N_REF, N_PLANT, N_GN}, 1, -1},                        /* nested */
  {4, {3, 4, 8, 3}, {N_X, N_REF, N_PLANT, N_GS}, 1, -1},                        /* sliding */
  {4, {3, 4, 8, 4}, {N_X, N_REF, N_PLANT, N_GN}, 11, -1},                       /* nested_lyapunov */
  {4, {3, 4, 8, 3}, {N_X, N_REF, N_PLANT, N_GS}, 2, -1},                        /* sliding_surface */
  {6, {3, 4, 8, 8, 4, 1}, {N_X, N_REF, N_PLANT, N_PLANT, N_GN, N_UMAX}, 4, 5},  /* stage_nested */
  {6, {3, 4, 8, 8, 3, 1}, {N_X, N_REF, N_PLANT, N_PLANT, N_GS, N_UMAX}, 4, 5},  /* stage_sliding */
};

#define PI 3.14159265358979323846
static const double SPECIAL[] = {
  NAN, -NAN, INFINITY, -INFINITY, 0.0, -0.0,
  4.9406564584124654e-324, -4.9406564584124654e-324, 1e-310, 2.2250738585072014e-308,
  1.7976931348623157e308, -1.7976931348623157e308, 1e300, -1e300, 1e154, -1e154, 1e18,
  PI, -PI, PI / 2, -PI / 2, 2 * PI, 1e-6, 1e-7, 9.99e-7, 1.0, -1.0, 1e-300,
  3.4028234663852886e38, -3.4028234663852886e38, 3.5e38, 1.1754943508222875e-38,
  1.401298464324817e-45, 1e-40, -1e-40, 1e20, -1e20, 65504.0, 1e-20,
};
#define NSPECIAL ((int)(sizeof SPECIAL / sizeof SPECIAL[0]))

typedef struct {
  const uint8_t *p;
  size_t n;
} Rd;

static int rd_byte(Rd *r, int *b)
{
  if (r->n == 0) {
    return 0;
  }
  *b = *r->p;
  r->p++;
  r->n--;
  return 1;
}

static double decode(Rd *r, double nom)
{
  int t, b;
  double v;
  if (!rd_byte(r, &t)) {
    return nom;
  }
  switch (t & 7) {
  case 3:
    return rd_byte(r, &b) ? nom * ((double)(b - 128) / 32.0) : nom;
  case 4:
  case 5:
    return rd_byte(r, &b) ? SPECIAL[b % NSPECIAL] : nom;
  case 6:
  case 7:
    if (r->n < sizeof v) {
      return nom;
    }
    memcpy(&v, r->p, sizeof v);
    r->p += sizeof v;
    r->n -= sizeof v;
    return v;
  default:
    return nom;
  }
}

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

#define ARGS2 a[0], a[1]
#define ARGS3 a[0], a[1], a[2]
#define ARGS4 a[0], a[1], a[2], a[3]
#define ARGS6 a[0], a[1], a[2], a[3], a[4], a[5]
#define FUNCS(X) \
  X(0, plant_rhs, 3) X(1, flat_map, 2) X(2, flat_inverse, 2) X(3, h_p, 2) \
  X(4, ref_bezier, 2) X(5, ref_sine, 2) X(6, nested, 4) X(7, sliding, 4) \
  X(8, nested_lyapunov, 4) X(9, sliding_surface, 4) X(10, stage_nested, 6) \
  X(11, stage_sliding, 6)

#define CASE_D(i, name, k) case i: return maglev_##name(ARGS##k, o);
#define CASE_F(i, name, k) case i: return maglevf_##name(ARGS##k, o);
#define CASE_DB(i, name, k) case i: return maglev_##name##_batch(n, ARGS##k, o, st);
#define CASE_FB(i, name, k) case i: return maglevf_##name##_batch(n, ARGS##k, o, st);

static int call_d(int f, const double *const *a, double *o)
{
  switch (f) { FUNCS(CASE_D) default: abort(); }
}

static int call_f(int f, const float *const *a, float *o)
{
  switch (f) { FUNCS(CASE_F) default: abort(); }
}

static long call_db(int f, long n, const double *const *a, double *o, int *st)
{
  switch (f) { FUNCS(CASE_DB) default: abort(); }
}

static long call_fb(int f, long n, const float *const *a, float *o, int *st)
{
  switch (f) { FUNCS(CASE_FB) default: abort(); }
}

/* one row's outputs (as doubles) for status s; umax: that row's limit or 0 */
static void check_row(int s, const double *out, int nout, int has_limit, double umax)
{
  int i;
  if (s < MAGLEV_OK || s > MAGLEV_ERR_NULL) {
    abort();
  }
  for (i = 0; i < nout; ++i) {
    if (s != MAGLEV_OK && !(out[i] == SENT)) {
      abort(); /* written on error */
    }
    if (s == MAGLEV_OK && !isfinite(out[i])) {
      abort(); /* non-finite on success */
    }
  }
  if (s == MAGLEV_OK && has_limit && umax > 0.0 && !(fabs(out[nout - 1]) <= umax)) {
    abort(); /* the stages' voltage limit */
  }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
  static double in[MAXARG][MAXROWS * MAXLEN];
  static float inf_[MAXARG][MAXROWS * MAXLEN];
  double outd[MAXROWS * MAXOUT + GUARD], one[MAXOUT], o1[MAXOUT];
  float outf[MAXROWS * MAXOUT + GUARD], onef[MAXOUT];
  const double *ad[MAXARG], *ad1[MAXARG];
  const float *af[MAXARG], *af1[MAXARG];
  int st[MAXROWS], s, f, mode, isf, isb, rows, null_arg, b, k, j, r, i, w, nbad;
  long ret;
  const Fn *fn;
  Rd rd;
  if (size == 0) {
    return 0;
  }
  f = data[0] % NF;
  fn = &FN[f];
  mode = size > 1 ? data[1] : 0;
  rd.p = data + 2;
  rd.n = size > 2 ? size - 2 : 0;
  isf = mode & 1;
  isb = (mode >> 1) & 1;
  rows = isb ? ((mode >> 2) & 3) + 1 : 1;
  null_arg = -1; /* 0..nin-1 an input, nin out, nin + 1 status (batch) */
  if (((mode >> 4) & 7) == 7 && rd_byte(&rd, &b)) {
    null_arg = b % (fn->nin + 1 + isb);
  }
  for (k = 0; k < fn->nin; ++k) {
    for (r = 0; r < rows; ++r) {
      for (j = 0; j < fn->len[k]; ++j) {
        double v = decode(&rd, fn->nom[k][j]);
        in[k][r * fn->len[k] + j] = v;
        inf_[k][r * fn->len[k] + j] = to_float(v);
      }
    }
    ad[k] = null_arg == k ? NULL : in[k];
    af[k] = null_arg == k ? NULL : inf_[k];
  }
  for (i = 0; i < MAXROWS * MAXOUT + GUARD; ++i) {
    outd[i] = SENT;
    outf[i] = (float)SENT;
  }
  for (r = 0; r < MAXROWS; ++r) {
    st[r] = -99;
  }
  w = f * 4 + isf * 2 + isb;
  if (!isb) {
    if (isf) {
      s = call_f(f, af, null_arg == fn->nin ? NULL : outf);
      for (i = 0; i < fn->nout; ++i) {
        outd[i] = (double)outf[i];
      }
    } else {
      s = call_d(f, ad, null_arg == fn->nin ? NULL : outd);
    }
    if (null_arg >= 0 && s != MAGLEV_ERR_NULL) {
      abort();
    }
    check_row(s, outd, fn->nout, fn->umax_arg >= 0,
              fn->umax_arg >= 0 ? (isf ? (double)inf_[fn->umax_arg][0] : in[fn->umax_arg][0])
                                : 0.0);
    counts[w][s]++;
  } else {
    int *stp = null_arg == fn->nin + 1 ? NULL : st;
    if (isf) {
      ret = call_fb(f, rows, af, null_arg == fn->nin ? NULL : outf, stp);
      for (i = 0; i < rows * fn->nout; ++i) {
        outd[i] = (double)outf[i];
      }
    } else {
      ret = call_db(f, rows, ad, null_arg == fn->nin ? NULL : outd, stp);
    }
    if (stp == NULL) {
      if (ret != -1) {
        abort();
      }
      for (i = 0; i < rows * fn->nout; ++i) {
        if (!(outd[i] == SENT)) {
          abort();
        }
      }
    } else {
      nbad = 0;
      for (r = 0; r < rows; ++r) {
        s = st[r];
        if (null_arg >= 0 && s != MAGLEV_ERR_NULL) {
          abort();
        }
        check_row(s, &outd[r * fn->nout], fn->nout, fn->umax_arg >= 0,
                  fn->umax_arg >= 0 ? (isf ? (double)inf_[fn->umax_arg][r]
                                           : in[fn->umax_arg][r])
                                    : 0.0);
        nbad += s != MAGLEV_OK;
        counts[w][s]++;
        if (null_arg < 0) { /* the row agrees with the single-point call */
          int s1;
          for (k = 0; k < fn->nin; ++k) {
            ad1[k] = &in[k][r * fn->len[k]];
            af1[k] = &inf_[k][r * fn->len[k]];
          }
          for (i = 0; i < fn->nout; ++i) {
            one[i] = SENT;
            onef[i] = (float)SENT;
          }
          if (isf) {
            s1 = call_f(f, af1, onef);
            for (i = 0; i < fn->nout; ++i) {
              one[i] = (double)onef[i];
            }
          } else {
            s1 = call_d(f, ad1, one);
          }
          if (s1 != s) {
            abort();
          }
          memcpy(o1, &outd[r * fn->nout], (size_t)fn->nout * sizeof o1[0]);
          if (memcmp(o1, one, (size_t)fn->nout * sizeof one[0]) != 0) {
            abort();
          }
        }
      }
      if (ret != nbad) {
        abort();
      }
      for (r = rows; r < MAXROWS; ++r) {
        if (st[r] != -99) {
          abort(); /* status written past n */
        }
      }
    }
  }
  for (i = rows * fn->nout; i < MAXROWS * MAXOUT + GUARD; ++i) {
    if (!(isf ? outf[i] == (float)SENT : outd[i] == SENT)) {
      abort(); /* written past the outputs */
    }
  }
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

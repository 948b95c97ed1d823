/* libFuzzer harness over the whole public C API: every function of generated/manifest.json
 * in both variants (maglev_* double, maglevf_* float) and their _batch forms.
 * Built by `python -m maglev_sym.embedded fuzz` with
 *   clang -fsanitize=fuzzer,address,undefined
 * Data layout:
 *   byte 0  function (mod NF, the manifest order: MAGLEV_FOR_EACH_FUNCTION)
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
 * the outputs (guard words); for the stages |u| <= umax on success (umax NaN or <= 0: an
 * error, +inf: no limit); batch:
 * the return value is the number of nonzero statuses (-1 for status == NULL) and every
 * row agrees with the single-point call. A violation calls abort().
 * Compiled with -DMAGLEV_FUZZ_REPLAY (no libFuzzer) it gets a main() that runs the
 * files named on the command line and prints how many reached each status. Test code. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"

#define NF HARNESS_NF
#define NTF MAGLEV_NTICK_FUNCTIONS
/* counted entries: function x {double, double batch, float, float batch}, then the tick
 * functions x {double, float} */
#define NW (4 * NF + 2 * NTF)
#define MAXROWS 4
#define MAXARG HARNESS_MAXARG
#define MAXLEN HARNESS_MAXLEN
#define MAXOUT HARNESS_MAXOUT
#define GUARD 4
#define SENT (-7777.0)

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static long counts[NW][8];

/* one row per function of the X-macro: kinds, lengths and nominal (valid) values */
typedef struct {
  const char *name;
  int nin;                  /* input arguments */
  int nout;
  const char *kind[MAXARG]; /* argument kinds ("none" past nin) */
  int len[MAXARG];          /* MAGLEV_LEN_<kind> */
  double nom[MAXARG][MAXLEN]; /* MAGLEV_DEFAULT_<kind> */
} Fn;

#define FN_ROW(name, na, no, k0, k1, k2, k3, k4, k5)                                        \
  {#name, na, no, {#k0, #k1, #k2, #k3, #k4, #k5},                                          \
   {MAGLEV_LEN_##k0, MAGLEV_LEN_##k1, MAGLEV_LEN_##k2, MAGLEV_LEN_##k3, MAGLEV_LEN_##k4,   \
    MAGLEV_LEN_##k5},                                                                      \
   {MAGLEV_DEFAULT_##k0, MAGLEV_DEFAULT_##k1, MAGLEV_DEFAULT_##k2, MAGLEV_DEFAULT_##k3,    \
    MAGLEV_DEFAULT_##k4, MAGLEV_DEFAULT_##k5}},
static const Fn FN[NF] = {MAGLEV_FOR_EACH_FUNCTION(FN_ROW)};

/* index of the argument of kind `kind` of fn, or -1 (the stages' voltage limit "umax") */
static int arg_of_kind(const Fn *fn, const char *kind)
{
  int k;
  for (k = 0; k < fn->nin; ++k) {
    if (strcmp(fn->kind[k], kind) == 0) {
      return k;
    }
  }
  return -1;
}

#define PI 3.14159265358979323846
static const double SPECIAL[] = {
  NAN, -NAN, INFINITY, -INFINITY, 0.0, -0.0,
  4.9406564584124654e-324, -4.9406564584124654e-324, 1e-310, 2.2250738585072014e-308,
  1.7976931348623157e308, -1.7976931348623157e308, 1e300, -1e300, 1e154, -1e154, 1e18,
  PI, -PI, PI / 2, -PI / 2, 2 * PI, MAGLEV_SIN_MIN, 0.1 * MAGLEV_SIN_MIN,
  0.999 * MAGLEV_SIN_MIN, MAGLEV_P_MIN, 1.0, -1.0, 1e-300,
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

#define CASE_D(name, na, no, k0, k1, k2, k3, k4, k5) \
  case HN_##name: return maglev_##name(HARNESS_ARGS##na(a), o);
#define CASE_F(name, na, no, k0, k1, k2, k3, k4, k5) \
  case HN_##name: return maglevf_##name(HARNESS_ARGS##na(a), o);
#define CASE_DB(name, na, no, k0, k1, k2, k3, k4, k5) \
  case HN_##name: return maglev_##name##_batch(n, HARNESS_ARGS##na(a), o, st);
#define CASE_FB(name, na, no, k0, k1, k2, k3, k4, k5) \
  case HN_##name: return maglevf_##name##_batch(n, HARNESS_ARGS##na(a), o, st);

static int call_d(int f, const double *const *a, double *o)
{
  switch (f) { MAGLEV_FOR_EACH_FUNCTION(CASE_D) default: abort(); }
}

static int call_f(int f, const float *const *a, float *o)
{
  switch (f) { MAGLEV_FOR_EACH_FUNCTION(CASE_F) default: abort(); }
}

static long call_db(int f, long n, const double *const *a, double *o, int *st)
{
  switch (f) { MAGLEV_FOR_EACH_FUNCTION(CASE_DB) default: abort(); }
}

static long call_fb(int f, long n, const float *const *a, float *o, int *st)
{
  switch (f) { MAGLEV_FOR_EACH_FUNCTION(CASE_FB) default: abort(); }
}

/* the tick-count time entry points (MAGLEV_FOR_EACH_TICK_FUNCTION), selected by byte 0
 * = NF + index: byte 1 the mode (bit 0 float, bits 4-6 == 7 NULL pointer chosen by the
 * next byte: ticks, tick, parameters, out); then a tag byte for the tick count (odd: the
 * next 4 bytes, little-endian; else 1000), then tick period and parameters as above */
#define TENUM(name, base, kind) TN_##name,
enum { MAGLEV_FOR_EACH_TICK_FUNCTION(TENUM) TN_COUNT };
typedef struct {
  const char *name;
  int base; /* HN_<base>: its output count */
  int len;
  double nom[MAXLEN];
} TFn;
#define TFN_ROW(name, base, kind) {#name, HN_##base, MAGLEV_LEN_##kind, MAGLEV_DEFAULT_##kind},
static const TFn TFN[NTF] = {MAGLEV_FOR_EACH_TICK_FUNCTION(TFN_ROW)};
static const double TICK_NOM[MAGLEV_NTICK] = MAGLEV_DEFAULT_tick;
#define TCASE_D(name, base, kind) case TN_##name: return maglev_##name(k, t, p, o);
#define TCASE_F(name, base, kind) case TN_##name: return maglevf_##name(k, t, p, o);

static int tcall_d(int f, const uint32_t *k, const double *t, const double *p, double *o)
{
  switch (f) { MAGLEV_FOR_EACH_TICK_FUNCTION(TCASE_D) default: abort(); }
}

static int tcall_f(int f, const uint32_t *k, const float *t, const float *p, float *o)
{
  switch (f) { MAGLEV_FOR_EACH_TICK_FUNCTION(TCASE_F) default: abort(); }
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
  if (s == MAGLEV_OK && has_limit && !(umax > 0.0)) {
    abort(); /* a NaN or non-positive limit is MAGLEV_ERR_PARAM, not "no limit" */
  }
}

static void fuzz_tick(int f, int mode, Rd *rd)
{
  const TFn *fn = &TFN[f];
  const int isf = mode & 1;
  const int nout = FN[fn->base].nout;
  double td[MAGLEV_NTICK], pd[MAXLEN], outd[MAXOUT + GUARD];
  float tf[MAGLEV_NTICK], pf[MAXLEN], outf[MAXOUT + GUARD];
  uint32_t k = 1000u;
  int null_arg = -1, b, j, s, i;
  if (((mode >> 4) & 7) == 7 && rd_byte(rd, &b)) {
    null_arg = b % 4;
  }
  if (rd_byte(rd, &b) && (b & 1) && rd->n >= 4) {
    k = (uint32_t)rd->p[0] | ((uint32_t)rd->p[1] << 8) | ((uint32_t)rd->p[2] << 16) |
        ((uint32_t)rd->p[3] << 24);
    rd->p += 4;
    rd->n -= 4;
  }
  for (j = 0; j < MAGLEV_NTICK; ++j) {
    td[j] = decode(rd, TICK_NOM[j]);
    tf[j] = to_float(td[j]);
  }
  for (j = 0; j < fn->len; ++j) {
    pd[j] = decode(rd, fn->nom[j]);
    pf[j] = to_float(pd[j]);
  }
  for (i = 0; i < MAXOUT + GUARD; ++i) {
    outd[i] = SENT;
    outf[i] = (float)SENT;
  }
  if (isf) {
    s = tcall_f(f, null_arg == 0 ? NULL : &k, null_arg == 1 ? NULL : tf,
                null_arg == 2 ? NULL : pf, null_arg == 3 ? NULL : outf);
    for (i = 0; i < MAXOUT + GUARD; ++i) {
      outd[i] = (double)outf[i];
    }
  } else {
    s = tcall_d(f, null_arg == 0 ? NULL : &k, null_arg == 1 ? NULL : td,
                null_arg == 2 ? NULL : pd, null_arg == 3 ? NULL : outd);
  }
  if (null_arg >= 0 && s != MAGLEV_ERR_NULL) {
    abort();
  }
  check_row(s, outd, nout, 0, 0.0);
  for (i = nout; i < MAXOUT + GUARD; ++i) {
    if (!(outd[i] == SENT)) {
      abort(); /* written past the outputs */
    }
  }
  counts[4 * NF + 2 * f + isf][s]++;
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
  int umax_arg;
  Rd rd;
  if (size == 0) {
    return 0;
  }
  f = data[0] % (NF + NTF);
  if (f >= NF) {
    rd.p = data + 2;
    rd.n = size > 2 ? size - 2 : 0;
    fuzz_tick(f - NF, size > 1 ? data[1] : 0, &rd);
    return 0;
  }
  fn = &FN[f];
  umax_arg = arg_of_kind(fn, "umax");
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
    check_row(s, outd, fn->nout, umax_arg >= 0,
              umax_arg >= 0 ? (isf ? (double)inf_[umax_arg][0] : in[umax_arg][0])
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
        check_row(s, &outd[r * fn->nout], fn->nout, umax_arg >= 0,
                  umax_arg >= 0 ? (isf ? (double)inf_[umax_arg][r]
                                           : in[umax_arg][r])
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
  for (w = 0; w < NW; ++w) { /* entry w = 4 * function + 2 * float + batch, then ticks */
    if (w >= 4 * NF) {
      printf("function %d %s%s:", w, ((w - 4 * NF) & 1) ? "maglevf_" : "maglev_",
             TFN[(w - 4 * NF) / 2].name);
    } else {
      printf("function %d %s%s%s:", w, (w & 2) ? "maglevf_" : "maglev_", FN[w / 4].name,
             (w & 1) ? "_batch" : "");
    }
    for (st = 0; st < 8; ++st) {
      printf(" %ld", counts[w][st]);
    }
    printf("\n");
  }
  return 0;
}
#endif

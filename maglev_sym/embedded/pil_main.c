/* Processor-in-the-loop firmware: runs the generated C on the target and reports
 * every result bit-exactly (hex) through semihosting; the host compares.
 *
 *   N <v> <i> <status> <u>        nested controller on the recorded closed loop
 *   S <fn> <v> <j> <status> <out> every function of MAGLEV_FOR_EACH_FUNCTION on the
 *                                 subset (v: f float, d double)
 *   M <i> <sinf> <cosf> <sin> <cos>  libm at the recorded angle x1 (float and double)
 *   K <fn> <v> <typ> <worst>      peak stack of one call, including libm (painting):
 *                                 typ over the subset, worst also with huge arguments
 *   L <v> <step> <x1> <x2> <x3> <u>  closed loop on the target (d: maglev_simulate,
 *                                    double controller; f: pil_loop_float)
 *   R <v> <status>                closed-loop status
 *   E <v> <i> <status> <untouched>  error path i (pil_adv_*): status, and 1 if no output
 *                                   was written (outputs pre-filled with a sentinel)
 *   T <v> <i> <status> <untouched> <out>  tick-count time entry point call i (pil_tk_*)
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "harness.h"
#include "maglev_sim.h"
#include "pil_data.h" /* written by maglev_sym.embedded.pil: one pil_arg_<kind> per kind */
#include "pil_loop.h"
#include "semihost.h"

#define NFN HARNESS_NF
#define MAXARG HARNESS_MAXARG
#define MAXLEN HARNESS_MAXLEN
#define MAXOUT HARNESS_MAXOUT
#define PAINT 0xA5A5A5A5u

/* every function of the X-macro with the data of each argument kind */
typedef struct {
  const char *name;
  int nin;
  int nout;
  const PilArg *arg[MAXARG];
  int len[MAXARG];
} pil_fn_t;
#define PIL_ROW(name, na, no, k0, k1, k2, k3, k4, k5)                                        \
  {#name, na, no, {&pil_arg_##k0, &pil_arg_##k1, &pil_arg_##k2, &pil_arg_##k3,               \
                   &pil_arg_##k4, &pil_arg_##k5},                                           \
   {MAGLEV_LEN_##k0, MAGLEV_LEN_##k1, MAGLEV_LEN_##k2, MAGLEV_LEN_##k3, MAGLEV_LEN_##k4,    \
    MAGLEV_LEN_##k5}},
static const pil_fn_t fns[NFN] = {MAGLEV_FOR_EACH_FUNCTION(PIL_ROW)};

extern uint32_t _stack_bottom;

static uint32_t bits32(float v)
{
  uint32_t b;
  memcpy(&b, &v, sizeof b);
  return b;
}

static uint64_t bits64(double v)
{
  uint64_t b;
  memcpy(&b, &v, sizeof b);
  return b;
}

/* adversarial values of the first input of the first argument (the angle x1, the flat
 * angle F1 or the time t) for the stack probe: huge arguments take libm's long argument
 * reduction */
#define NADV 7
static const double adv_d[NADV] = {1e30, 1e300, -1.7e308, 1e6, 1e-30, 3.0e38, 1e15};
static const float adv_f[NADV] = {1e30f, 3.0e38f, -3.4e38f, 1e6f, 1e-30f, 1e15f, 7.0e4f};

/* the stack pointer at the last call of a generated function (set by call_d / call_f
 * just before the call: the callee's frames, libm included, are all below it) */
static uint32_t *volatile call_sp;

#define READ_SP(dst) __asm__ volatile("mov %0, sp" : "=r"(dst))

#define PIL_CASE_D(name, na, no, k0, k1, k2, k3, k4, k5) \
  case HN_##name: return maglev_##name(HARNESS_ARGS##na(a), out);
#define PIL_CASE_F(name, na, no, k0, k1, k2, k3, k4, k5) \
  case HN_##name: return maglevf_##name(HARNESS_ARGS##na(a), out);

/* fn on subset point j (adv >= 0: with the adversarial first input adv) */
static int call_d(int fn, long j, int adv, double *out)
{
  double buf[MAXARG][MAXLEN];
  const double *a[MAXARG];
  uint32_t *sp;
  int i, k;
  for (i = 0; i < fns[fn].nin; ++i) {
    const PilArg *src = fns[fn].arg[i];
    for (k = 0; k < fns[fn].len[i]; ++k) {
      buf[i][k] = src->d[src->stride * j + k];
    }
    a[i] = buf[i];
  }
  if (adv >= 0) {
    buf[0][0] = adv_d[adv];
  }
  READ_SP(sp);
  call_sp = sp;
  switch (fn) {
    MAGLEV_FOR_EACH_FUNCTION(PIL_CASE_D)
  default:
    return -1;
  }
}

static int call_f(int fn, long j, int adv, float *out)
{
  float buf[MAXARG][MAXLEN];
  const float *a[MAXARG];
  uint32_t *sp;
  int i, k;
  for (i = 0; i < fns[fn].nin; ++i) {
    const PilArg *src = fns[fn].arg[i];
    for (k = 0; k < fns[fn].len[i]; ++k) {
      buf[i][k] = src->f[src->stride * j + k];
    }
    a[i] = buf[i];
  }
  if (adv >= 0) {
    buf[0][0] = adv_f[adv];
  }
  READ_SP(sp);
  call_sp = sp;
  switch (fn) {
    MAGLEV_FOR_EACH_FUNCTION(PIL_CASE_F)
  default:
    return -1;
  }
}

/* Peak stack of fn (variant v), libm included, over every subset point (and, with
 * with_adv, every adversarial input): the painted words overwritten below the stack
 * pointer of the call (call_sp). */
static uint32_t __attribute__((noinline)) stack_probe(int fn, int v, int with_adv)
{
  uint32_t *sp;
  volatile uint32_t *p; /* volatile: the paint loop must not become a memset call */
  long j;
  double outd[MAXOUT];
  float outf[MAXOUT];
  __asm__ volatile("mov %0, sp" : "=r"(sp));
  for (p = &_stack_bottom; p < sp; ++p) {
    *p = PAINT;
  }
  for (j = with_adv ? -NADV : 0; j < pil_m; ++j) {
    const long k = (j < 0) ? 0 : j;
    const int adv = (j < 0) ? (int)(j + NADV) : -1;
    if (v == 0) {
      (void)call_f(fn, k, adv, outf);
    } else {
      (void)call_d(fn, k, adv, outd);
    }
  }
  for (p = &_stack_bottom; p < sp && *p == PAINT; ++p) {
  }
  return (uint32_t)((uintptr_t)call_sp - (uintptr_t)p);
}

#define SENTINEL (-7777.0)

/* the tick-count time entry points (MAGLEV_FOR_EACH_TICK_FUNCTION) */
#define PIL_TENUM(name, base, kind) PT_##name,
enum { MAGLEV_FOR_EACH_TICK_FUNCTION(PIL_TENUM) PIL_NTF };

/* tick call i of pil_tk_* in variant v (0 float, 1 double): status, outputs, untouched */
static int call_tick(long i, int v, int *untouched, int *nout, float *of, double *od)
{
  const uint32_t k = pil_tk_ticks[i];
  const double *ad = &pil_tk_d[pil_tk_w * i];
  const float *af = &pil_tk_f[pil_tk_w * i];
  int j, s;
  for (j = 0; j < MAXOUT; ++j) {
    od[j] = SENTINEL;
    of[j] = (float)SENTINEL;
  }
  *nout = 0;
  switch (pil_tk_fn[i]) {
#define PIL_TCASE(name, base, kind)                                                          \
  case PT_##name:                                                                           \
    *nout = fns[HN_##base].nout;                                                            \
    s = (v == 0) ? maglevf_##name(&k, af, af + MAGLEV_NTICK, of)                            \
                 : maglev_##name(&k, ad, ad + MAGLEV_NTICK, od);                            \
    break;
    MAGLEV_FOR_EACH_TICK_FUNCTION(PIL_TCASE)
  default:
    s = -1;
    break;
  }
  *untouched = 1;
  for (j = 0; j < MAXOUT; ++j) {
    if (!(od[j] == SENTINEL) || !(of[j] == (float)SENTINEL)) {
      *untouched = 0;
    }
  }
  return s;
}

/* error path i of pil_adv_* in variant v (0 float, 1 double); *untouched: no output
 * written */
static int call_adv(long i, int v, int *untouched)
{
  const int fn = pil_adv_fn[i];
  const double *ad[MAXARG];
  const float *af[MAXARG];
  double od[MAXOUT];
  float of[MAXOUT];
  long off = 0;
  int k, s;
  for (k = 0; k < fns[fn].nin; ++k) {
    ad[k] = &pil_adv_d[pil_adv_w * i + off];
    af[k] = &pil_adv_f[pil_adv_w * i + off];
    off += fns[fn].len[k];
  }
  for (k = 0; k < MAXOUT; ++k) {
    od[k] = SENTINEL;
    of[k] = (float)SENTINEL;
  }
  if (v == 0) {
    switch (fn) {
#define PIL_ADV_F(name, na, no, k0, k1, k2, k3, k4, k5) \
  case HN_##name: s = maglevf_##name(HARNESS_ARGS##na(af), of); break;
      MAGLEV_FOR_EACH_FUNCTION(PIL_ADV_F)
    default:
      s = -1;
      break;
    }
  } else {
    switch (fn) {
#define PIL_ADV_D(name, na, no, k0, k1, k2, k3, k4, k5) \
  case HN_##name: s = maglev_##name(HARNESS_ARGS##na(ad), od); break;
      MAGLEV_FOR_EACH_FUNCTION(PIL_ADV_D)
    default:
      s = -1;
      break;
    }
  }
  *untouched = 1;
  for (k = 0; k < MAXOUT; ++k) {
    if (!(od[k] == SENTINEL) || !(of[k] == (float)SENTINEL)) {
      *untouched = 0;
    }
  }
  return s;
}

static void emit_f(long step, const double *x, double u)
{
  sh_text("L f");
  sh_dec(step);
  sh_hex64(bits64(x[0]));
  sh_hex64(bits64(x[1]));
  sh_hex64(bits64(x[2]));
  sh_hex64(bits64(u));
  sh_flush();
}

#define LOOP_MAX 4001
static double lt[LOOP_MAX], lx[MAGLEV_NX * LOOP_MAX], lu[LOOP_MAX], lr[LOOP_MAX], le[LOOP_MAX];

int main(void)
{
  long i, rows = 0;
  int fn, k, s;
  double metrics[MAGLEV_NMETRICS];

  sh_puts("BEGIN maglev PIL\n");
  /* 1. the controller on the recorded closed loop, both variants */
  for (i = 0; i < pil_n; ++i) {
    float uf = 0.0f;
    double ud = 0.0;
    s = maglevf_nested(&pil_xf[MAGLEV_NX * i], &pil_rf[MAGLEV_NREF * i], pil_p_plantf,
                       pil_p_nestedf, &uf);
    sh_text("N f");
    sh_dec(i);
    sh_dec(s);
    sh_hex32(bits32(uf));
    sh_flush();
    s = maglev_nested(&pil_xd[MAGLEV_NX * i], &pil_rd[MAGLEV_NREF * i], pil_p_plant,
                      pil_p_nested, &ud);
    sh_text("N d");
    sh_dec(i);
    sh_dec(s);
    sh_hex64(bits64(ud));
    sh_flush();
    sh_text("M");
    sh_dec(i);
    sh_hex32(bits32(sinf(pil_xf[MAGLEV_NX * i])));
    sh_hex32(bits32(cosf(pil_xf[MAGLEV_NX * i])));
    sh_hex64(bits64(sin(pil_xd[MAGLEV_NX * i])));
    sh_hex64(bits64(cos(pil_xd[MAGLEV_NX * i])));
    sh_flush();
  }
  /* 2. every function on the subset */
  for (fn = 0; fn < NFN; ++fn) {
    for (i = 0; i < pil_m; ++i) {
      float of[MAXOUT];
      double od[MAXOUT];
      s = call_f(fn, i, -1, of);
      sh_text("S ");
      sh_text(fns[fn].name);
      sh_text(" f");
      sh_dec(i);
      sh_dec(s);
      for (k = 0; s == MAGLEV_OK && k < fns[fn].nout; ++k) {
        sh_hex32(bits32(of[k]));
      }
      sh_flush();
      s = call_d(fn, i, -1, od);
      sh_text("S ");
      sh_text(fns[fn].name);
      sh_text(" d");
      sh_dec(i);
      sh_dec(s);
      for (k = 0; s == MAGLEV_OK && k < fns[fn].nout; ++k) {
        sh_hex64(bits64(od[k]));
      }
      sh_flush();
    }
  }
  /* 3. stack: each function's peak below the caller's stack pointer */
  for (fn = 0; fn < NFN; ++fn) {
    sh_text("K ");
    sh_text(fns[fn].name);
    sh_text(" f");
    sh_dec((long)stack_probe(fn, 0, 0));
    sh_dec((long)stack_probe(fn, 0, 1));
    sh_flush();
    sh_text("K ");
    sh_text(fns[fn].name);
    sh_text(" d");
    sh_dec((long)stack_probe(fn, 1, 0));
    sh_dec((long)stack_probe(fn, 1, 1));
    sh_flush();
  }
  /* 4. closed loops on the target */
  if (pil_loop_steps + 1 <= LOOP_MAX) {
    s = maglev_simulate(MAGLEV_CTRL_NESTED, MAGLEV_REF_SINE, pil_x0, pil_p_plant, pil_p_plant,
                        pil_p_nested, pil_p_sine, pil_dt, pil_loop_steps, 0, MAGLEV_NO_LIMIT, lt,
                        lx, lu, lr,
                        le, &rows, metrics);
    for (i = 0; i < rows; ++i) {
      sh_text("L d");
      sh_dec(i);
      sh_hex64(bits64(lx[MAGLEV_NX * i]));
      sh_hex64(bits64(lx[MAGLEV_NX * i + 1]));
      sh_hex64(bits64(lx[MAGLEV_NX * i + 2]));
      sh_hex64(bits64(lu[i]));
      sh_flush();
    }
    sh_text("R d");
    sh_dec(s);
    sh_flush();
  }
  s = pil_loop_float(pil_x0, pil_p_plant, pil_p_plantf, pil_p_nestedf, pil_p_sinef, pil_dt,
                     pil_loop_steps, emit_f);
  sh_text("R f");
  sh_dec(s);
  sh_flush();
  /* 5. error paths on the target: NaN, inf, subnormal and invalid parameters, bad limits,
   * singular x1, zero current, negative radicand */
  for (i = 0; i < pil_adv_n; ++i) {
    int v, untouched;
    for (v = 0; v < 2; ++v) {
      s = call_adv(i, v, &untouched);
      sh_text(v == 0 ? "E f" : "E d");
      sh_dec(i);
      sh_dec(s);
      sh_dec(untouched);
      sh_flush();
    }
  }
  /* 6. the tick-count time entry points: error paths and accuracy to 2^32 - 1 ticks */
  for (i = 0; i < pil_tk_n; ++i) {
    int v, untouched, nout;
    for (v = 0; v < 2; ++v) {
      float of[MAXOUT];
      double od[MAXOUT];
      s = call_tick(i, v, &untouched, &nout, of, od);
      sh_text(v == 0 ? "T f" : "T d");
      sh_dec(i);
      sh_dec(s);
      sh_dec(untouched);
      for (k = 0; k < nout && s == MAGLEV_OK; ++k) {
        if (v == 0) {
          sh_hex32(bits32(of[k]));
        } else {
          sh_hex64(bits64(od[k]));
        }
      }
      sh_flush();
    }
  }
  sh_puts("END\n");
  return 0;
}

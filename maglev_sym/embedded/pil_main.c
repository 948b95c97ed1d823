/* Processor-in-the-loop firmware: runs the generated C on the target and reports
 * every result bit-exactly (hex) through semihosting; the host compares.
 *
 *   N <v> <i> <status> <u>        nested controller on the recorded closed loop
 *   S <fn> <v> <j> <status> <out> every function on the subset (v: f float, d double)
 *   M <i> <sinf> <cosf> <sin> <cos>  libm at the recorded angle x1 (float and double)
 *   K <fn> <v> <typ> <worst>      peak stack of one call, including libm (painting):
 *                                 typ over the subset, worst also with huge arguments
 *   L <v> <step> <x1> <x2> <x3> <u>  closed loop on the target (d: maglev_simulate,
 *                                    double controller; f: pil_loop_float)
 *   R <v> <status>                closed-loop status
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "maglev.h"
#include "maglev_f32.h"
#include "maglev_sim.h"
#include "pil_data.h"
#include "pil_loop.h"
#include "semihost.h"

#define NFN 12
#define PAINT 0xA5A5A5A5u
static const char *const fn_names[NFN] = {
  "plant_rhs", "flat_map", "flat_inverse", "h_p", "ref_bezier", "ref_sine",
  "nested", "sliding", "nested_lyapunov", "sliding_surface", "stage_nested", "stage_sliding"};
static const int fn_nout[NFN] = {3, 3, 3, 2, 4, 4, 1, 1, 11, 2, 4, 4};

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

/* adversarial first inputs (angle, flat angle or time) for the stack probe:
 * huge arguments take libm's long argument reduction */
#define NADV 7
static const double adv_d[NADV] = {1e30, 1e300, -1.7e308, 1e6, 1e-30, 3.0e38, 1e15};
static const float adv_f[NADV] = {1e30f, 3.0e38f, -3.4e38f, 1e6f, 1e-30f, 1e15f, 7.0e4f};

/* the stack pointer at the last call of a generated function (set by call_d / call_f
 * just before the call: the callee's frames, libm included, are all below it) */
static uint32_t *volatile call_sp;

#define READ_SP(dst) __asm__ volatile("mov %0, sp" : "=r"(dst))

static int call_d(int fn, long j, int adv, double *out)
{
  double x[3], F[3], r[4], t = pil_st[j], u = pil_su[j];
  uint32_t *sp;
  int k;
  for (k = 0; k < 3; ++k) {
    x[k] = pil_sx[3 * j + k];
    F[k] = pil_sF[3 * j + k];
  }
  for (k = 0; k < 4; ++k) {
    r[k] = pil_sr[4 * j + k];
  }
  if (adv >= 0) {
    x[0] = adv_d[adv];
    F[0] = adv_d[adv];
    t = adv_d[adv];
  }
  READ_SP(sp);
  call_sp = sp;
  switch (fn) {
  case 0: return maglev_plant_rhs(x, &u, pil_plant, out);
  case 1: return maglev_flat_map(x, pil_plant, out);
  case 2: return maglev_flat_inverse(F, pil_plant, out);
  case 3: return maglev_h_p(x, pil_plant, out);
  case 4: return maglev_ref_bezier(&t, pil_bezier, out);
  case 5: return maglev_ref_sine(&t, pil_sine, out);
  case 6: return maglev_nested(x, r, pil_plant, pil_nested, out);
  case 7: return maglev_sliding(x, r, pil_plant, pil_sliding, out);
  case 8: return maglev_nested_lyapunov(x, r, pil_plant, pil_nested, out);
  case 9: return maglev_sliding_surface(x, r, pil_plant, pil_sliding, out);
  case 10: return maglev_stage_nested(x, r, pil_plant, pil_plant_ctrl, pil_nested, pil_umax, out);
  case 11:
    return maglev_stage_sliding(x, r, pil_plant, pil_plant_ctrl, pil_sliding, pil_umax, out);
  default: return -1;
  }
}

static int call_f(int fn, long j, int adv, float *out)
{
  float x[3], F[3], r[4], t = pil_stf[j], u = pil_suf[j];
  uint32_t *sp;
  int k;
  for (k = 0; k < 3; ++k) {
    x[k] = pil_sxf[3 * j + k];
    F[k] = pil_sFf[3 * j + k];
  }
  for (k = 0; k < 4; ++k) {
    r[k] = pil_srf[4 * j + k];
  }
  if (adv >= 0) {
    x[0] = adv_f[adv];
    F[0] = adv_f[adv];
    t = adv_f[adv];
  }
  READ_SP(sp);
  call_sp = sp;
  switch (fn) {
  case 0: return maglevf_plant_rhs(x, &u, pil_plantf, out);
  case 1: return maglevf_flat_map(x, pil_plantf, out);
  case 2: return maglevf_flat_inverse(F, pil_plantf, out);
  case 3: return maglevf_h_p(x, pil_plantf, out);
  case 4: return maglevf_ref_bezier(&t, pil_bezierf, out);
  case 5: return maglevf_ref_sine(&t, pil_sinef, out);
  case 6: return maglevf_nested(x, r, pil_plantf, pil_nestedf, out);
  case 7: return maglevf_sliding(x, r, pil_plantf, pil_slidingf, out);
  case 8: return maglevf_nested_lyapunov(x, r, pil_plantf, pil_nestedf, out);
  case 9: return maglevf_sliding_surface(x, r, pil_plantf, pil_slidingf, out);
  case 10:
    return maglevf_stage_nested(x, r, pil_plantf, pil_plant_ctrlf, pil_nestedf, pil_umaxf, out);
  case 11:
    return maglevf_stage_sliding(x, r, pil_plantf, pil_plant_ctrlf, pil_slidingf, pil_umaxf,
                                 out);
  default: return -1;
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
  double outd[11];
  float outf[11];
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
static double lt[LOOP_MAX], lx[3 * LOOP_MAX], lu[LOOP_MAX], lr[LOOP_MAX], le[LOOP_MAX];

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
    s = maglevf_nested(&pil_xf[3 * i], &pil_rf[4 * i], pil_plantf, pil_nestedf, &uf);
    sh_text("N f");
    sh_dec(i);
    sh_dec(s);
    sh_hex32(bits32(uf));
    sh_flush();
    s = maglev_nested(&pil_xd[3 * i], &pil_rd[4 * i], pil_plant, pil_nested, &ud);
    sh_text("N d");
    sh_dec(i);
    sh_dec(s);
    sh_hex64(bits64(ud));
    sh_flush();
    sh_text("M");
    sh_dec(i);
    sh_hex32(bits32(sinf(pil_xf[3 * i])));
    sh_hex32(bits32(cosf(pil_xf[3 * i])));
    sh_hex64(bits64(sin(pil_xd[3 * i])));
    sh_hex64(bits64(cos(pil_xd[3 * i])));
    sh_flush();
  }
  /* 2. every function on the subset */
  for (fn = 0; fn < NFN; ++fn) {
    for (i = 0; i < pil_m; ++i) {
      float of[11];
      double od[11];
      s = call_f(fn, i, -1, of);
      sh_text("S ");
      sh_text(fn_names[fn]);
      sh_text(" f");
      sh_dec(i);
      sh_dec(s);
      for (k = 0; s == MAGLEV_OK && k < fn_nout[fn]; ++k) {
        sh_hex32(bits32(of[k]));
      }
      sh_flush();
      s = call_d(fn, i, -1, od);
      sh_text("S ");
      sh_text(fn_names[fn]);
      sh_text(" d");
      sh_dec(i);
      sh_dec(s);
      for (k = 0; s == MAGLEV_OK && k < fn_nout[fn]; ++k) {
        sh_hex64(bits64(od[k]));
      }
      sh_flush();
    }
  }
  /* 3. stack: each function's peak below the caller's stack pointer */
  for (fn = 0; fn < NFN; ++fn) {
    sh_text("K ");
    sh_text(fn_names[fn]);
    sh_text(" f");
    sh_dec((long)stack_probe(fn, 0, 0));
    sh_dec((long)stack_probe(fn, 0, 1));
    sh_flush();
    sh_text("K ");
    sh_text(fn_names[fn]);
    sh_text(" d");
    sh_dec((long)stack_probe(fn, 1, 0));
    sh_dec((long)stack_probe(fn, 1, 1));
    sh_flush();
  }
  /* 4. closed loops on the target */
  if (pil_loop_steps + 1 <= LOOP_MAX) {
    s = maglev_simulate(MAGLEV_CTRL_NESTED, MAGLEV_REF_SINE, pil_x0, pil_plant, pil_plant,
                        pil_nested, pil_sine, pil_dt, pil_loop_steps, 0, 0.0, lt, lx, lu, lr,
                        le, &rows, metrics);
    for (i = 0; i < rows; ++i) {
      sh_text("L d");
      sh_dec(i);
      sh_hex64(bits64(lx[3 * i]));
      sh_hex64(bits64(lx[3 * i + 1]));
      sh_hex64(bits64(lx[3 * i + 2]));
      sh_hex64(bits64(lu[i]));
      sh_flush();
    }
    sh_text("R d");
    sh_dec(s);
    sh_flush();
  }
  s = pil_loop_float(pil_x0, pil_plant, pil_plantf, pil_nestedf, pil_sinef, pil_dt,
                     pil_loop_steps, emit_f);
  sh_text("R f");
  sh_dec(s);
  sh_flush();
  sh_puts("END\n");
  return 0;
}

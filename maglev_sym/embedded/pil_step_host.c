/* Host twin of the step PIL firmware (pil_step_main.c): the same pil_step_cases.c and
 * generated C compiled natively, linked with -Wl,--wrap= each of sinf, cosf, expf and
 * sincosf (GCC fuses sinf and cosf of one argument into glibc's sincosf).
 *
 *   pil_step_host loop          every closed loop natively (the host's plant and libm),
 *                               the firmware's I / U / R lines
 *   pil_step_host replay        reads the trace firmware's output on stdin and runs the
 *                               same steps on the target's measurements, each float libm
 *                               call answered with the target's logged result for the
 *                               same function and argument on that line
 *   pil_step_host replay-raw    the same with the host's own libm
 *
 * Replay prints "H <case> <scen> <k> <status> <u> <r0> <r1> <r2> <r3>" per sample, "J
 * <case> <scen> <status>" per init and at the end "M <host calls without a target record>
 * <target records the host did not ask for>" (its compiler merged them). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pil_step.h"

#define LM_MAX 32

float __real_sinf(float x);
float __real_cosf(float x);
float __real_expf(float x);
float __wrap_sinf(float x);
float __wrap_cosf(float x);
float __wrap_expf(float x);
void __real_sincosf(float x, float *s, float *c);
void __wrap_sincosf(float x, float *s, float *c);

static int substitute;
static struct {
  char kind;
  uint32_t arg, res;
  int used;
} q[LM_MAX];
static int nq;
static long mismatches;
static long unused;

static uint32_t bits32(float v)
{
  uint32_t b;
  memcpy(&b, &v, sizeof b);
  return b;
}

static float of_bits(uint32_t b)
{
  float v;
  memcpy(&v, &b, sizeof v);
  return v;
}

/* the target's result of the call kind(x) on this line (any position: the two compilers
 * may order, merge or fuse the calls differently), else the host's r, counted */
static float replayed(char kind, float x, float r)
{
  int i;
  if (!substitute) {
    return r;
  }
  for (i = 0; i < nq; ++i) {
    if ((q[i].kind == kind) && (q[i].arg == bits32(x))) {
      q[i].used = 1;
      return of_bits(q[i].res);
    }
  }
  mismatches += 1;
  return r;
}

float __wrap_sinf(float x)
{
  return replayed('s', x, __real_sinf(x));
}

float __wrap_cosf(float x)
{
  return replayed('c', x, __real_cosf(x));
}

float __wrap_expf(float x)
{
  return replayed('e', x, __real_expf(x));
}

/* glibc's fused sinf + cosf (GCC merges the two calls of one argument on the host) */
void __wrap_sincosf(float x, float *s, float *c)
{
  float rs;
  float rc;
  __real_sincosf(x, &rs, &rc);
  *s = replayed('s', x, rs);
  *c = replayed('c', x, rc);
}

static void print_init(int c, int scen, int status)
{
  printf("I %d %d %d\n", c, scen, status);
}

static void print_sample(const pil_sample_t *s)
{
  printf("U %d %d %ld %d %08lx %08lx %08lx %08lx %08lx %08lx %08lx 0 0 0 0\n", s->c, s->scen,
         s->k, s->status, (unsigned long)bits32(s->u), (unsigned long)bits32(s->y[0]),
         (unsigned long)bits32(s->y[1]), (unsigned long)bits32(s->r[0]),
         (unsigned long)bits32(s->r[1]), (unsigned long)bits32(s->r[2]),
         (unsigned long)bits32(s->r[3]));
}

/* the libm records at the end of a line, from token tok on */
static void load_records(char *tok)
{
  nq = 0;
  while ((tok != NULL) && (nq < LM_MAX)) {
    char *a = strtok(NULL, " \n");
    char *r = strtok(NULL, " \n");
    if ((a == NULL) || (r == NULL)) {
      break;
    }
    q[nq].kind = tok[0];
    q[nq].arg = (uint32_t)strtoul(a, NULL, 16);
    q[nq].res = (uint32_t)strtoul(r, NULL, 16);
    q[nq].used = 0;
    nq += 1;
    tok = strtok(NULL, " \n");
  }
}

static void end_line(void)
{
  int i;
  for (i = 0; i < nq; ++i) {
    unused += q[i].used ? 0 : 1; /* calls the host did not make (merged) */
  }
  nq = 0;
}

static void replay_init(int c, int scen)
{
  const pil_case_t *cs = &pil_cases[c];
  int s = cs->init();
  if ((s == 0) && (scen == 0)) {
    s = pil_plants[cs->plant].osc_init();
  }
  end_line();
  printf("J %d %d %d\n", c, scen, s);
}

/* one U line: the target's measurements y (tokens 6 and 7), the host's own reference */
static void replay_sample(int c, int scen, long k, char **f)
{
  const pil_case_t *cs = &pil_cases[c];
  const pil_plant_t *pl = &pil_plants[cs->plant];
  float y[PIL_NY];
  float r[PIL_NR] = {0.0f, 0.0f, 0.0f, 0.0f};
  float u = 0.0f;
  uint32_t t = 0u;
  int i;
  int s;
  for (i = 0; i < PIL_NY; ++i) {
    y[i] = of_bits((uint32_t)strtoul(f[6 + i], NULL, 16));
  }
  s = (scen == 0) ? pl->osc_next(r, &t) : pl->bezier((uint32_t)k, r, &t);
  if (s == 0) {
    s = cs->step(y, r, &u, &t);
  }
  end_line();
  printf("H %d %d %ld %d %08lx %08lx %08lx %08lx %08lx\n", c, scen, k, s,
         (unsigned long)bits32(u), (unsigned long)bits32(r[0]), (unsigned long)bits32(r[1]),
         (unsigned long)bits32(r[2]), (unsigned long)bits32(r[3]));
}

static int replay(void)
{
  static char line[2048];
  while (fgets(line, sizeof line, stdin) != NULL) {
    char *f[16];
    int n = 0;
    char *tok = strtok(line, " \n");
    int fields = (line[0] == 'I') ? 4 : ((line[0] == 'U') ? 16 : 0);
    if (fields == 0) {
      continue;
    }
    while ((tok != NULL) && (n < fields)) {
      f[n++] = tok;
      tok = (n < fields) ? strtok(NULL, " \n") : tok;
    }
    if (n < fields) {
      return 2;
    }
    load_records(strtok(NULL, " \n"));
    if (line[0] == 'I') {
      replay_init(atoi(f[1]), atoi(f[2]));
    } else {
      replay_sample(atoi(f[1]), atoi(f[2]), atol(f[3]), f);
    }
  }
  printf("M %ld %ld\n", mismatches, unused);
  return 0;
}

int main(int argc, char **argv)
{
  int c;
  int scen;
  if ((argc == 2) && (strcmp(argv[1], "loop") == 0)) {
    for (c = 0; c < pil_n_cases; ++c) {
      for (scen = 0; scen < PIL_SCEN; ++scen) {
        printf("R %d %d %d\n", c, scen, pil_step_loop(c, scen, print_init, print_sample));
      }
    }
    return 0;
  }
  if ((argc == 2) && (strncmp(argv[1], "replay", 6) == 0)) {
    substitute = (strcmp(argv[1], "replay") == 0) ? 1 : 0;
    return replay();
  }
  fprintf(stderr, "usage: pil_step_host loop | replay | replay-raw\n");
  return 2;
}

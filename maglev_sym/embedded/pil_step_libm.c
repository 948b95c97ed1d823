/* The trace build of the step PIL (linked with -Wl,--wrap=sinf,--wrap=cosf,--wrap=expf):
 * every float libm call of the generated code is logged with its argument and result
 * (pil_step_main.c prints them), so that the host twin can replay the target's libm.
 * The timing build does not link this file (the counts are of the plain calls). */
#include <stdint.h>
#include <string.h>

void pil_libm_log(char kind, uint32_t arg, uint32_t res);
float __real_sinf(float x);
float __real_cosf(float x);
float __real_expf(float x);
float __wrap_sinf(float x);
float __wrap_cosf(float x);
float __wrap_expf(float x);

static float logged(char kind, float x, float r)
{
  uint32_t a;
  uint32_t b;
  memcpy(&a, &x, sizeof a);
  memcpy(&b, &r, sizeof b);
  pil_libm_log(kind, a, b);
  return r;
}

float __wrap_sinf(float x)
{
  return logged('s', x, __real_sinf(x));
}

float __wrap_cosf(float x)
{
  return logged('c', x, __real_cosf(x));
}

float __wrap_expf(float x)
{
  return logged('e', x, __real_expf(x));
}

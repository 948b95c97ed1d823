/* Smallest firmware that calls one controller: linked with --gc-sections, its size
 * minus that of the same image without the call (MAGLEV_FOOTPRINT_NONE) is the
 * flash/RAM cost of the controller including libm and the soft-float helpers it
 * pulls in. Select with -DMAGLEV_FOOTPRINT_FLOAT, -DMAGLEV_FOOTPRINT_DOUBLE or
 * -DMAGLEV_FOOTPRINT_NONE; the volatile inputs are present in all three. Test code. */
#include "maglev.h"
#include "maglev_f32.h"

int main(void);

static volatile float in_f[19] = {0.4f, 0.1f, 5.46f, 0.4f, 0.05f, -0.02f, 0.01f, 9.9081e-6f,
                                  0.01f, 0.2f, 0.6f, 9.81f, 0.009f, 0.2703f, 4.5f, 1.0f, 3.0f,
                                  1.5f, 1.0f};
static volatile double in_d[19] = {0.4, 0.1, 5.46, 0.4, 0.05, -0.02, 0.01, 9.9081e-6, 0.01, 0.2,
                                   0.6, 9.81, 0.009, 0.2703, 4.5, 1.0, 3.0, 1.5, 1.0};
static volatile float out_f;
static volatile double out_d;

int main(void)
{
  float vf[19], uf = 0.0f;
  double vd[19], ud = 0.0;
  int i, s = 0;
  for (i = 0; i < 19; ++i) {
    vf[i] = in_f[i];
    vd[i] = in_d[i];
  }
#if defined(MAGLEV_FOOTPRINT_FLOAT)
  s = maglevf_nested(&vf[0], &vf[3], &vf[7], &vf[15], &uf);
#elif defined(MAGLEV_FOOTPRINT_DOUBLE)
  s = maglev_nested(&vd[0], &vd[3], &vd[7], &vd[15], &ud);
#else
  uf = vf[0];
  ud = vd[0];
#endif
  (void)vf;
  (void)vd;
  out_f = uf;
  out_d = ud;
  return s;
}

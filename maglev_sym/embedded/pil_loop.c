/* Closed loop with the single-precision controller; see pil_loop.h. */
#include "pil_loop.h"

#include "maglev.h"
#include "maglev_f32.h"

static int control(const double *x, double t, const float *plantf, const float *gainsf,
                   const float *sinef, double *u)
{
  float xf[MAGLEV_NX], rf[MAGLEV_NREF], tf = (float)t, uf = 0.0f;
  int i, s;
  for (i = 0; i < MAGLEV_NX; ++i) {
    xf[i] = (float)x[i];
  }
  s = maglevf_ref_sine(&tf, sinef, rf);
  if (s == MAGLEV_OK) {
    s = maglevf_nested(xf, rf, plantf, gainsf, &uf);
  }
  if (s == MAGLEV_OK) {
    *u = (double)uf;
  }
  return s;
}

int pil_loop_float(const double *x0, const double *plant, const float *plantf,
                   const float *gainsf, const float *sinef, double dt, long n_steps,
                   pil_emit_fn emit)
{
  static const double c_stage[4] = {0.0, 0.5, 0.5, 1.0};
  double x[MAGLEV_NX], xs[MAGLEV_NX], k[4][MAGLEV_NX];
  long step;
  int i, j, s = MAGLEV_OK;
  for (i = 0; i < MAGLEV_NX; ++i) {
    x[i] = x0[i];
  }
  for (step = 0; step <= n_steps && s == MAGLEV_OK; ++step) {
    const double t = (double)step * dt;
    double u0 = 0.0;
    s = control(x, t, plantf, gainsf, sinef, &u0);
    if (s != MAGLEV_OK) {
      break;
    }
    emit(step, x, u0);
    if (step == n_steps) {
      break;
    }
    for (j = 0; j < 4 && s == MAGLEV_OK; ++j) {
      double us = u0;
      for (i = 0; i < MAGLEV_NX; ++i) {
        xs[i] = (j == 0) ? x[i] : x[i] + c_stage[j] * dt * k[j - 1][i];
      }
      if (j > 0) {
        s = control(xs, t + c_stage[j] * dt, plantf, gainsf, sinef, &us);
      }
      if (s == MAGLEV_OK) {
        s = maglev_plant_rhs(xs, &us, plant, k[j]);
      }
    }
    if (s == MAGLEV_OK) {
      for (i = 0; i < MAGLEV_NX; ++i) {
        x[i] = x[i] + dt / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
      }
    }
  }
  return s;
}

/* The instruction-mix firmware of the step PIL (maglev_sym.embedded.pil_step_mix): per
 * case, three steps under QEMU's instruction trace (-d exec, one instruction per block):
 * a first sample at the sine scenario's start (it starts the observer), a second one (a
 * typical step), and the grid's worst accepted state (pil_mix_worst, from the timing run:
 * index into the plant's grid as in pil_step_grid).  The host finds each step in the
 * trace by the address of its <pf><controller>_step. */
#include <stdint.h>

#include "pil_step.h"
#include "semihost.h"

extern const long pil_mix_worst[];

static void three_steps(int c)
{
  const pil_case_t *cs = &pil_cases[c];
  const pil_plant_t *pl = &pil_plants[cs->plant];
  const long nz = pil_n_grid_z;
  const long idx = pil_mix_worst[c];
  const long ix = idx / (pl->n_grid_r * nz);
  const long ir = (idx / nz) % pl->n_grid_r;
  const float *x = &pl->grid_x[pl->nx * ix];
  float y[PIL_NY];
  float u = 0.0f;
  uint32_t t = 0u;
  int i;
  for (i = 0; i < PIL_NY; ++i) {
    y[i] = (float)pl->x0[0][pl->meas[i]];
  }
  (void)cs->init();
  (void)cs->step(y, pl->grid_r, &u, &t);
  (void)cs->step(y, pl->grid_r, &u, &t);
  for (i = 0; i < PIL_NY; ++i) {
    y[i] = x[pl->meas[i]];
  }
  cs->set(x, pil_grid_z[idx % nz]);
  (void)cs->step(y, &pl->grid_r[PIL_NR * ir], &u, &t);
}

int main(void)
{
  int c;
  sh_puts("BEGIN step mix\n");
  for (c = 0; c < pil_n_cases; ++c) {
    three_steps(c);
  }
  sh_puts("END\n");
  return 0;
}

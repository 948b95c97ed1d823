/* Closed loop with the single-precision controller: shared, unchanged, by the
 * firmware (target) and by its host twin, so that their trajectories can be
 * compared step by step. Test code, not part of the generated library. */
#ifndef MAGLEV_PIL_LOOP_H
#define MAGLEV_PIL_LOOP_H

/* called once per step with the state at t = step*dt and the input applied from t on */
typedef void (*pil_emit_fn)(long step, const double *x, double u);

/* Fixed-step RK4 of the plant (1) in double (maglev_plant_rhs); the float
 * controller maglevf_nested is evaluated at every RK4 stage on the state
 * rounded to float, with the float sine reference maglevf_ref_sine at the
 * stage time rounded to float (continuous-time control, like maglev_simulate).
 * Returns MAGLEV_OK after n_steps steps, else the first failing status. */
int pil_loop_float(const double *x0, const double *plant, const float *plantf,
                   const float *gainsf, const float *sinef, double dt, long n_steps,
                   pil_emit_fn emit);

#endif /* MAGLEV_PIL_LOOP_H */

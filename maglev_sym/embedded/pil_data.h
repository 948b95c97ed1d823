/* Data of the processor-in-the-loop run, written by maglev_sym.embedded.pil
 * into pil_data.c (hex floating literals: exact) from a host closed-loop run. */
#ifndef MAGLEV_PIL_DATA_H
#define MAGLEV_PIL_DATA_H

/* the recorded closed loop: n states and references (double, and rounded to float) */
extern const long pil_n;
extern const double pil_xd[], pil_rd[];
extern const float pil_xf[], pil_rf[];
/* a subset of m points with every function's inputs: x, u, F = flat_map(x), ref, t */
extern const long pil_m;
extern const double pil_sx[], pil_su[], pil_sF[], pil_sr[], pil_st[];
extern const float pil_sxf[], pil_suf[], pil_sFf[], pil_srf[], pil_stf[];
/* parameter vectors */
extern const double pil_plant[], pil_nested[], pil_sliding[], pil_sine[], pil_bezier[];
extern const float pil_plantf[], pil_nestedf[], pil_slidingf[], pil_sinef[], pil_bezierf[];
/* the fused stages: the controller's model plant_ctrl (mismatched) and the limit umax */
extern const double pil_plant_ctrl[], pil_umax[];
extern const float pil_plant_ctrlf[], pil_umaxf[];
/* closed loops run on the target: initial state, step, number of steps */
extern const double pil_x0[], pil_dt;
extern const long pil_loop_steps;

#endif /* MAGLEV_PIL_DATA_H */

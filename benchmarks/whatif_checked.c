/* The loop of what-ifs A and B (see whatif.c) in its own translation unit: it calls the
 * checked public API of the library translation unit (whatif.c -DWI_LIB_ONLY), as
 * maglev_sim.c did before fused stages, so nothing is inlined across the call. */
#undef WI_LIB_ONLY
#undef WI_MINMAX
#define WI_CHECKED_API 1
#include "whatif.c"

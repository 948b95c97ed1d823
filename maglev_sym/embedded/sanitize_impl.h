/* Body of the sanitizer test driver, included once per precision by
 * sanitize_driver.c with REAL (double or float), API(name) (maglev_##name or
 * maglevf_##name), SFX(name) (a per-precision suffix) and HUGE_FINITE defined.
 * Every function comes from MAGLEV_FOR_EACH_FUNCTION; every error case from
 * harness_cases.h. Test code, not part of the generated library. */

/* double -> REAL without undefined behaviour (saturate beyond the largest finite) */
static REAL SFX(to_real)(double v)
{
  if (v > (double)HUGE_FINITE) {
    return (REAL)HUGE_FINITE;
  }
  if (v < -(double)HUGE_FINITE) {
    return (REAL)(-HUGE_FINITE);
  }
  return (REAL)v;
}

#define SAN_CASE(name, na, no, k0, k1, k2, k3, k4, k5) \
  case HN_##name: return API(name)(HARNESS_ARGS##na(a), o);
#define SAN_CASE_B(name, na, no, k0, k1, k2, k3, k4, k5) \
  case HN_##name: return API(name##_batch)(n, HARNESS_ARGS##na(a), o, st);

static int SFX(dispatch)(int fn, REAL *const *a, REAL *o)
{
  switch (fn) {
    MAGLEV_FOR_EACH_FUNCTION(SAN_CASE)
  default:
    return -1;
  }
}

static long SFX(dispatch_batch)(int fn, long n, REAL *const *a, REAL *o, int *st)
{
  switch (fn) {
    MAGLEV_FOR_EACH_FUNCTION(SAN_CASE_B)
  default:
    return -2;
  }
}
#undef SAN_CASE
#undef SAN_CASE_B

/* one call on exact-size heap copies of the inputs (so that any read past a
 * documented length is an AddressSanitizer report); in[i] == NULL passes NULL.
 * out_null passes NULL for out. The output buffer is filled with SENTINEL. */
static int SFX(call)(const struct desc *d, REAL *const in[MAXARG], int out_null, REAL *out)
{
  REAL *buf[MAXARG] = {0};
  REAL *o = NULL;
  int i, j, s;
  for (i = 0; i < d->nin; ++i) {
    if (in[i] != NULL) {
      buf[i] = (REAL *)xmalloc((size_t)d->len[i] * sizeof(REAL));
      for (j = 0; j < d->len[i]; ++j) {
        buf[i][j] = in[i][j];
      }
    }
  }
  if (!out_null) {
    o = (REAL *)xmalloc((size_t)d->nout * sizeof(REAL));
    for (j = 0; j < d->nout; ++j) {
      o[j] = (REAL)SENTINEL;
    }
  }
  s = SFX(dispatch)(d->fn, buf, o);
  for (j = 0; o != NULL && j < d->nout; ++j) {
    out[j] = o[j];
  }
  free(o);
  for (i = 0; i < MAXARG; ++i) {
    free(buf[i]);
  }
  return s;
}

/* the nominal point MAGLEV_DEFAULT_<kind> of every argument */
static void SFX(base)(const struct desc *d, REAL store[MAXARG][MAXLEN], REAL *in[MAXARG])
{
  int i, j;
  for (i = 0; i < MAXARG; ++i) {
    in[i] = NULL;
    if (i < d->nin) {
      for (j = 0; j < d->len[i]; ++j) {
        store[i][j] = SFX(to_real)(d->nom[i][j]);
      }
      in[i] = store[i];
    }
  }
}

/* check one call: status in range, expected status (if >= 0), outputs untouched on
 * error and finite on success */
static void SFX(expect)(const struct desc *d, REAL *const in[MAXARG], int out_null, int want,
                        const char *what)
{
  REAL out[MAXOUT];
  int j, s;
  int ua = -1, ue = -1; /* the argument and element of a voltage limit (harness_cases.h) */
  for (j = 0; j < d->nin && ua < 0; ++j) {
    ue = hc_limit_elem(d->kind[j]);
    ua = ue >= 0 ? j : -1;
  }
  for (j = 0; j < MAXOUT; ++j) {
    out[j] = (REAL)SENTINEL;
  }
  s = SFX(call)(d, in, out_null, out);
  ++n_calls;
  if (s < MAGLEV_OK || s > MAGLEV_ERR_NULL) {
    fail(PREC, d->name, what, "status out of range", s);
    return;
  }
  if (want >= 0 && s != want) {
    char msg[64];
    snprintf(msg, sizeof msg, "expected status %d", want);
    fail(PREC, d->name, what, msg, s);
  }
  if (out_null) {
    return;
  }
  for (j = 0; j < d->nout; ++j) {
    if (s != MAGLEV_OK && !(out[j] == (REAL)SENTINEL)) {
      fail(PREC, d->name, what, "output written on error", s);
      return;
    }
    if (s == MAGLEV_OK && !isfinite(out[j])) {
      fail(PREC, d->name, what, "non-finite output on success", s);
      return;
    }
  }
  /* the voltage limit of the fused stages: |u| <= umax whenever umax > 0 (u: the last
   * output) */
  if (ua >= 0 && s == MAGLEV_OK && in[ua] != NULL) {
    const REAL lim = in[ua][ue];
    if (lim > (REAL)0.0 && !(fabs((double)out[d->nout - 1]) <= (double)lim)) {
      fail(PREC, d->name, what, "|u| > umax on success", s);
    }
  }
}

static void SFX(batch)(const struct desc *d)
{
  enum { NB = 5 };
  REAL *b[MAXARG] = {0};
  REAL *o;
  int st[NB], i, j, k, nbad = 0;
  long r;
  for (i = 0; i < d->nin; ++i) {
    const int n = d->len[i];
    b[i] = (REAL *)xmalloc((size_t)(NB * n) * sizeof(REAL));
    for (k = 0; k < NB; ++k) {
      for (j = 0; j < n; ++j) {
        b[i][k * n + j] = SFX(to_real)(d->nom[i][j]);
      }
    }
  }
  b[0][1 * d->len[0]] = (REAL)NAN;                      /* row 1: non-finite */
  /* row 3: +inf in the last argument (NaN in the voltage limit, where +inf means none) */
  b[d->nin - 1][3 * d->len[d->nin - 1]] =
      strcmp(d->kind[d->nin - 1], "umax") == 0 ? (REAL)NAN : (REAL)INFINITY;
  o = (REAL *)xmalloc((size_t)(NB * d->nout) * sizeof(REAL));
  r = SFX(dispatch_batch)(d->fn, NB, b, o, st);
  ++n_calls;
  for (k = 0; k < NB; ++k) {
    REAL *in[MAXARG] = {0};
    REAL out[MAXOUT];
    int s1;
    for (i = 0; i < d->nin; ++i) {
      in[i] = &b[i][k * d->len[i]];
    }
    s1 = SFX(call)(d, in, 0, out);
    if (s1 != st[k]) {
      fail(PREC, d->name, "batch", "row status differs from the single call", st[k]);
    }
    if (st[k] != MAGLEV_OK) {
      ++nbad;
    }
    for (j = 0; s1 == MAGLEV_OK && j < d->nout; ++j) {
      if (memcmp(&out[j], &o[k * d->nout + j], sizeof(REAL)) != 0) {
        fail(PREC, d->name, "batch", "row output differs from the single call", 0);
      }
    }
  }
  if (r != nbad || nbad != 2) {
    fail(PREC, d->name, "batch", "wrong failure count", (int)r);
  }
  if (SFX(dispatch_batch)(d->fn, 0, b, o, st) != 0 ||
      SFX(dispatch_batch)(d->fn, NB, b, o, NULL) != -1) {
    fail(PREC, d->name, "batch", "n = 0 or status = NULL mishandled", 0);
  }
  if (SFX(dispatch_batch)(d->fn, NB, b, NULL, st) != NB) {
    fail(PREC, d->name, "batch", "out = NULL must fail every row", 0);
  }
  for (k = 0; k < NB; ++k) {
    if (st[k] != MAGLEV_ERR_NULL) {
      fail(PREC, d->name, "batch", "out = NULL row status", st[k]);
    }
  }
  n_calls += 3;
  free(o);
  for (i = 0; i < d->nin; ++i) {
    free(b[i]);
  }
}

/* |a - b| <= tol (|a| + |b|) + tiny */
static int SFX(close)(REAL a, REAL b, double tol)
{
  const double da = (double)a, db = (double)b;
  return fabs(da - db) <= tol * (fabs(da) + fabs(db)) + 1e-300;
}

/* a fused RK4 stage against its parts (roles from harness_cases.h): u = clip(controller(
 * x, ref, plant_ctrl, gains)) with |u| <= umax (umax = +inf, MAGLEV_NO_LIMIT: none),
 * xdot = plant_rhs(x, u, plant); p (low gain) comes from plant_ctrl, not from the plant.
 * A limit that is NaN, <= 0 or subnormal is MAGLEV_ERR_PARAM (it used to mean "none"). */
static void SFX(stage_checks)(const hc_stage_t *hs)
{
  static const double limits[] = {(double)INFINITY, 1e30, 1e-3, 1.0, 5.0, 30.0, 1e4};
  static const double bad_limits[] = {0.0, -0.0, -1.0, -1e30, -(double)INFINITY, (double)NAN,
                                      1e-310};
  const struct desc *d = find_fn(hs->stage), *ctrl = find_fn(hs->ctrl), *rhs = find_fn(hs->rhs);
  const double tol = (sizeof(REAL) == sizeof(float)) ? 1e-4 : 1e-12;
  REAL store[MAXARG][MAXLEN], cst[MAXARG][MAXLEN], rst[MAXARG][MAXLEN];
  REAL *in[MAXARG], *cin[MAXARG], *rin[MAXARG];
  REAL out[MAXOUT], uc[MAXOUT], xd[MAXOUT];
  char what[96];
  int e, i, j, s, sc, sr;
  if (d == NULL || ctrl == NULL || rhs == NULL) {
    fail(PREC, hs->stage, "stage", "stage, controller or plant_rhs not in the X-macro", 0);
    return;
  }
  for (e = 0; e < (int)(sizeof bad_limits / sizeof bad_limits[0]); ++e) {
    SFX(base)(d, store, in);
    store[hs->umax_arg][0] = SFX(to_real)(bad_limits[e]);
    snprintf(what, sizeof what, "invalid umax = %g", bad_limits[e]);
    SFX(expect)(d, in, 0, MAGLEV_ERR_PARAM, what);
  }
  for (e = 0; e < (int)(sizeof limits / sizeof limits[0]); ++e) {
    const REAL *u_applied;
    SFX(base)(d, store, in);
    for (j = 0; j < d->len[hs->ctrl_plant_arg]; ++j) { /* the controller's own model */
      store[hs->ctrl_plant_arg][j] = SFX(to_real)(hc_model[j]);
    }
    /* +inf itself (MAGLEV_NO_LIMIT), not saturated by to_real */
    store[hs->umax_arg][0] = isinf(limits[e]) ? (REAL)INFINITY : SFX(to_real)(limits[e]);
    snprintf(what, sizeof what, "umax = %g", limits[e]);
    SFX(expect)(d, in, 0, MAGLEV_OK, what);
    s = SFX(call)(d, in, 0, out);
    SFX(base)(ctrl, cst, cin);
    for (i = 0; i < ctrl->nin; ++i) {
      for (j = 0; j < ctrl->len[i]; ++j) {
        cst[i][j] = store[hs->ctrl_from[i]][j];
      }
    }
    sc = SFX(call)(ctrl, cin, 0, uc);
    n_calls += 2;
    if (s != MAGLEV_OK || sc != MAGLEV_OK) {
      fail(PREC, d->name, what, "stage or controller failed", s);
      continue;
    }
    u_applied = &out[hs->u_out];
    if (limits[e] > 0.0 && fabs((double)uc[0]) > (double)store[hs->umax_arg][0]) {
      const REAL lim = store[hs->umax_arg][0];
      if (!(*u_applied == (uc[0] > (REAL)0.0 ? lim : -lim))) {
        fail(PREC, d->name, what, "u is not clipped to exactly +-umax", s);
      }
    } else if (!SFX(close)(*u_applied, uc[0], tol)) {
      fprintf(stderr, "  %s: stage u %.17g, controller u %.17g\n", what, (double)*u_applied,
              (double)uc[0]);
      fail(PREC, d->name, what, "u differs from the controller on plant_ctrl", s);
    }
    SFX(base)(rhs, rst, rin);
    for (i = 0; i < rhs->nin; ++i) {
      for (j = 0; j < rhs->len[i]; ++j) {
        rst[i][j] = hs->rhs_from[i] < 0 ? *u_applied : store[hs->rhs_from[i]][j];
      }
    }
    sr = SFX(call)(rhs, rin, 0, xd);
    ++n_calls;
    for (j = 0; j < rhs->nout; ++j) {
      if (sr != MAGLEV_OK || !SFX(close)(out[hs->xdot_out[j]], xd[j], tol)) {
        fprintf(stderr, "  %s: stage xdot%d %.17g, plant_rhs %.17g\n", what, j + 1,
                (double)out[hs->xdot_out[j]], (double)xd[j]);
        fail(PREC, d->name, what, "xdot differs from plant_rhs(x, u, plant)", sr);
      }
    }
  }
  /* the input gain is the controller's: a vanishing field of plant_ctrl is a low gain,
   * the same field of the simulated plant is not */
  if (hs->low_gain_elem >= 0) {
    SFX(base)(d, store, in);
    store[hs->ctrl_plant_arg][hs->low_gain_elem] = (REAL)1e-30;
    SFX(expect)(d, in, 0, MAGLEV_ERR_LOW_GAIN, "plant_ctrl field = 1e-30");
    SFX(base)(d, store, in);
    store[hs->plant_arg][hs->low_gain_elem] = (REAL)1e-30;
    SFX(expect)(d, in, 0, MAGLEV_OK, "plant field = 1e-30");
  } else {
    fail(PREC, d->name, "stage", "no plant field makes the input gain vanish", 0);
  }
}

static void SFX(run_all)(void)
{
  static const double extremes[] = {HUGE_FINITE, -HUGE_FINITE, 1e-300, -1e-300, 1e30, -1e30,
                                    1e-30, 4.9e-324, -0.0, 0.0, 1e15, 7.0e4};
  int f, i, j, e;
  for (f = 0; f < NFN; ++f) {
    const struct desc *d = &fns[f];
    REAL store[MAXARG][MAXLEN];
    REAL *in[MAXARG];
    char what[160];
    /* valid point */
    SFX(base)(d, store, in);
    SFX(expect)(d, in, 0, MAGLEV_OK, "valid");
    /* NULL in every argument, and NULL out */
    for (i = 0; i <= d->nin; ++i) {
      SFX(base)(d, store, in);
      if (i < d->nin) {
        in[i] = NULL;
      }
      snprintf(what, sizeof what, "NULL argument %d", i);
      SFX(expect)(d, in, i == d->nin, MAGLEV_ERR_NULL, what);
    }
    /* NaN / +inf / -inf in every element */
    for (i = 0; i < d->nin; ++i) {
      for (j = 0; j < d->len[i]; ++j) {
        for (e = 0; e < 3; ++e) {
          SFX(base)(d, store, in);
          store[i][j] = (e == 0) ? (REAL)NAN : (e == 1) ? (REAL)INFINITY : (REAL)(-INFINITY);
          snprintf(what, sizeof what, "non-finite arg %d[%d] (%d)", i, j, e);
          /* a limit (hc_limit): +inf is "no limit" in its element, NaN and -inf invalid */
          SFX(expect)(d, in, 0, hc_limit_elem(d->kind[i]) < 0 ? MAGLEV_ERR_NONFINITE
                                : (e == 1 && j == hc_limit_elem(d->kind[i])) ? MAGLEV_OK
                                : MAGLEV_ERR_PARAM, what);
        }
      }
    }
    /* invalid parameter vectors: each violates one declared constraint of its kind */
    for (i = 0; i < d->nin; ++i) {
      for (e = 0; e < HC_NINVALID; ++e) {
        if (strcmp(hc_invalid[e].kind, d->kind[i]) != 0) {
          continue;
        }
        SFX(base)(d, store, in);
        for (j = 0; j < d->len[i]; ++j) {
          store[i][j] = SFX(to_real)(hc_invalid[e].v[j]);
        }
        snprintf(what, sizeof what, "arg %d: %s", i, hc_invalid[e].what);
        SFX(expect)(d, in, 0, MAGLEV_ERR_PARAM, what);
      }
    }
    /* the wrapper's checks: singular gap, zero current, no real current */
    for (e = 0; e < HC_NSPECIAL; ++e) {
      if (strcmp(hc_special[e].fn, d->name) != 0) {
        continue;
      }
      SFX(base)(d, store, in);
      store[hc_special[e].arg][hc_special[e].elem] = SFX(to_real)(hc_special[e].value);
      SFX(expect)(d, in, 0, hc_special[e].status, hc_special[e].what);
    }
    for (e = 0; e < HC_NSTAGE; ++e) {
      if (strcmp(hc_stage[e].stage, d->name) == 0) {
        SFX(stage_checks)(&hc_stage[e]);
      }
    }
    /* extreme finite values in every element: any status, but the contract holds */
    for (i = 0; i < d->nin; ++i) {
      for (j = 0; j < d->len[i]; ++j) {
        for (e = 0; e < (int)(sizeof extremes / sizeof extremes[0]); ++e) {
          SFX(base)(d, store, in);
          store[i][j] = SFX(to_real)(extremes[e]);
          snprintf(what, sizeof what, "extreme arg %d[%d] = %g", i, j, extremes[e]);
          SFX(expect)(d, in, 0, -1, what);
        }
      }
    }
    /* deterministic pseudo-random inputs of every magnitude */
    for (e = 0; e < N_RANDOM; ++e) {
      SFX(base)(d, store, in);
      for (i = 0; i < d->nin; ++i) {
        for (j = 0; j < d->len[i]; ++j) {
          if (rnd() < 0.5) {
            store[i][j] = SFX(to_real)(random_value());
          }
        }
      }
      SFX(expect)(d, in, 0, -1, "random");
    }
    SFX(batch)(d);
    printf("covered %s %s\n", PREC, d->name);
  }
}

/* ---- the tick-count time entry points (MAGLEV_FOR_EACH_TICK_FUNCTION): valid tick
 * counts up to UINT32_MAX, NULL in every argument, non-finite and invalid tick periods
 * and parameter vectors (hc_invalid of the kinds "tick" and <kind>), extreme and random
 * values; exact-size heap copies; outputs untouched on error, finite on success ---- */
typedef int (*SFX(tick_fn))(const uint32_t *, const REAL *, const REAL *, REAL *);
struct SFX(tick_desc) {
  const char *name;
  SFX(tick_fn) f;
  const char *kind;
  int len;
  int base; /* HN_<base>: its output count */
  double nom[MAXLEN];
};
#define SAN_TICK_ROW(name, base, kind) \
  {#name, API(name), #kind, MAGLEV_LEN_##kind, HN_##base, MAGLEV_DEFAULT_##kind},
static const struct SFX(tick_desc) SFX(tick_fns)[] = {MAGLEV_FOR_EACH_TICK_FUNCTION(SAN_TICK_ROW)};
#undef SAN_TICK_ROW

static void SFX(tick_expect)(const struct SFX(tick_desc) *d, const uint32_t *k, const REAL *tick,
                             const REAL *refp, int out_null, int want, const char *what)
{
  uint32_t *hk = NULL;
  REAL *ht = NULL, *hp = NULL, *ho = NULL;
  int j, s;
  if (k != NULL) {
    hk = (uint32_t *)xmalloc(sizeof(uint32_t));
    hk[0] = k[0];
  }
  if (tick != NULL) {
    ht = (REAL *)xmalloc((size_t)MAGLEV_NTICK * sizeof(REAL));
    ht[0] = tick[0];
  }
  if (refp != NULL) {
    hp = (REAL *)xmalloc((size_t)d->len * sizeof(REAL));
    memcpy(hp, refp, (size_t)d->len * sizeof(REAL));
  }
  if (!out_null) {
    ho = (REAL *)xmalloc((size_t)fns[d->base].nout * sizeof(REAL));
    for (j = 0; j < fns[d->base].nout; ++j) {
      ho[j] = (REAL)SENTINEL;
    }
  }
  s = d->f(hk, ht, hp, ho);
  ++n_calls;
  if (s < MAGLEV_OK || s > MAGLEV_ERR_NULL) {
    fail(PREC, d->name, what, "status out of range", s);
  } else if (want >= 0 && s != want) {
    char msg[64];
    snprintf(msg, sizeof msg, "expected status %d", want);
    fail(PREC, d->name, what, msg, s);
  }
  for (j = 0; ho != NULL && j < fns[d->base].nout; ++j) {
    if (s != MAGLEV_OK && !(ho[j] == (REAL)SENTINEL)) {
      fail(PREC, d->name, what, "output written on error", s);
      break;
    }
    if (s == MAGLEV_OK && !isfinite(ho[j])) {
      fail(PREC, d->name, what, "non-finite output on success", s);
      break;
    }
  }
  free(hk);
  free(ht);
  free(hp);
  free(ho);
}

static void SFX(run_ticks)(void)
{
  static const uint32_t counts[] = {0u, 1u, 65535u, 65536u, 86400000u, 4294967295u};
  static const double extremes[] = {HUGE_FINITE, 1e-30, 1e30, 1.0, 1e-3, 7.0e4};
  int f, c, e, j, i;
  for (f = 0; f < (int)(sizeof SFX(tick_fns) / sizeof SFX(tick_fns)[0]); ++f) {
    const struct SFX(tick_desc) *d = &SFX(tick_fns)[f];
    const REAL tick0[MAGLEV_NTICK] = TICK_DEFAULT;
    REAL tick[MAGLEV_NTICK];
    REAL p[MAXLEN];
    REAL p0[MAXLEN];
    char what[160];
    uint32_t k = 1000u;
    for (j = 0; j < d->len; ++j) {
      p0[j] = SFX(to_real)(d->nom[j]);
    }
    for (c = 0; c < (int)(sizeof counts / sizeof counts[0]); ++c) {
      snprintf(what, sizeof what, "valid, ticks = %lu", (unsigned long)counts[c]);
      SFX(tick_expect)(d, &counts[c], tick0, p0, 0, MAGLEV_OK, what);
    }
    SFX(tick_expect)(d, NULL, tick0, p0, 0, MAGLEV_ERR_NULL, "NULL ticks");
    SFX(tick_expect)(d, &k, NULL, p0, 0, MAGLEV_ERR_NULL, "NULL tick");
    SFX(tick_expect)(d, &k, tick0, NULL, 0, MAGLEV_ERR_NULL, "NULL refp");
    SFX(tick_expect)(d, &k, tick0, p0, 1, MAGLEV_ERR_NULL, "NULL out");
    for (e = 0; e < 3; ++e) {
      const REAL bad = (e == 0) ? (REAL)NAN : (e == 1) ? (REAL)INFINITY : (REAL)(-INFINITY);
      tick[0] = bad;
      snprintf(what, sizeof what, "non-finite tick (%d)", e);
      SFX(tick_expect)(d, &k, tick, p0, 0, MAGLEV_ERR_NONFINITE, what);
      for (j = 0; j < d->len; ++j) {
        memcpy(p, p0, sizeof p);
        p[j] = bad;
        snprintf(what, sizeof what, "non-finite refp[%d] (%d)", j, e);
        SFX(tick_expect)(d, &k, tick0, p, 0, MAGLEV_ERR_NONFINITE, what);
      }
    }
    for (e = 0; e < HC_NINVALID; ++e) {
      const int is_tick = strcmp(hc_invalid[e].kind, "tick") == 0;
      if (!is_tick && strcmp(hc_invalid[e].kind, d->kind) != 0) {
        continue;
      }
      memcpy(p, p0, sizeof p);
      tick[0] = tick0[0];
      for (j = 0; j < (is_tick ? MAGLEV_NTICK : d->len); ++j) {
        if (is_tick) {
          tick[j] = SFX(to_real)(hc_invalid[e].v[j]);
        } else {
          p[j] = SFX(to_real)(hc_invalid[e].v[j]);
        }
      }
      SFX(tick_expect)(d, &k, tick, p, 0, MAGLEV_ERR_PARAM, hc_invalid[e].what);
    }
    for (e = 0; e < (int)(sizeof extremes / sizeof extremes[0]); ++e) {
      for (c = 0; c < (int)(sizeof counts / sizeof counts[0]); ++c) {
        tick[0] = SFX(to_real)(extremes[e]);
        snprintf(what, sizeof what, "tick = %g, ticks = %lu", extremes[e],
                 (unsigned long)counts[c]);
        SFX(tick_expect)(d, &counts[c], tick, p0, 0, -1, what);
        for (j = 0; j < d->len; ++j) {
          memcpy(p, p0, sizeof p);
          p[j] = SFX(to_real)(extremes[e]);
          SFX(tick_expect)(d, &counts[c], tick0, p, 0, -1, "extreme refp");
        }
      }
    }
    for (e = 0; e < N_RANDOM; ++e) {
      const uint32_t kr = (uint32_t)(rnd() * 4294967295.0);
      tick[0] = (rnd() < 0.5) ? SFX(to_real)(fabs(random_value())) : tick0[0];
      for (i = 0; i < d->len; ++i) {
        p[i] = (rnd() < 0.3) ? SFX(to_real)(random_value()) : p0[i];
      }
      SFX(tick_expect)(d, &kr, tick, p, 0, -1, "random");
    }
    printf("covered %s %s\n", PREC, d->name);
  }
}

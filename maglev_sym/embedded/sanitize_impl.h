/* Body of the sanitizer test driver, included once per precision by
 * sanitize_driver.c with REAL (double or float), API(name) (maglev_##name or
 * maglevf_##name), SFX(name) (a per-precision suffix) and HUGE_FINITE defined.
 * Test code, not part of the generated library. */

typedef int (*SFX(fn2))(const REAL *, const REAL *, REAL *);
typedef int (*SFX(fn3))(const REAL *, const REAL *, const REAL *, REAL *);
typedef int (*SFX(fn4))(const REAL *, const REAL *, const REAL *, const REAL *, REAL *);
typedef long (*SFX(bn2))(long, const REAL *, const REAL *, REAL *, int *);
typedef long (*SFX(bn3))(long, const REAL *, const REAL *, const REAL *, REAL *, int *);
typedef long (*SFX(bn4))(long, const REAL *, const REAL *, const REAL *, const REAL *, REAL *,
                         int *);
typedef int (*SFX(fn6))(const REAL *, const REAL *, const REAL *, const REAL *, const REAL *,
                        const REAL *, REAL *);
typedef long (*SFX(bn6))(long, const REAL *, const REAL *, const REAL *, const REAL *,
                         const REAL *, const REAL *, REAL *, int *);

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

struct SFX(desc) {
  const char *name;
  int nin;
  int kinds[MAXARG];
  int nout;
  int checks; /* CHK_* bits */
  SFX(fn2) f2;
  SFX(fn3) f3;
  SFX(fn4) f4;
  SFX(fn6) f6;
  SFX(bn2) b2;
  SFX(bn3) b3;
  SFX(bn4) b4;
  SFX(bn6) b6;
};

/* table entries by arity (the unused function pointers are null) */
#define E2(n, k0, k1, no, ch) \
  {#n, 2, {k0, k1, -1, -1, -1, -1}, no, ch, API(n), 0, 0, 0, API(n##_batch), 0, 0, 0}
#define E3(n, k0, k1, k2, no, ch) \
  {#n, 3, {k0, k1, k2, -1, -1, -1}, no, ch, 0, API(n), 0, 0, 0, API(n##_batch), 0, 0}
#define E4(n, k0, k1, k2, k3, no, ch) \
  {#n, 4, {k0, k1, k2, k3, -1, -1}, no, ch, 0, 0, API(n), 0, 0, 0, API(n##_batch), 0}
#define E6(n, k0, k1, k2, k3, k4, k5, no, ch) \
  {#n, 6, {k0, k1, k2, k3, k4, k5}, no, ch, 0, 0, 0, API(n), 0, 0, 0, API(n##_batch)}

static const struct SFX(desc) SFX(fns)[NFN] = {
  E3(plant_rhs, K_X, K_U, K_PLANT, 3, CHK_GAP),
  E2(flat_map, K_X, K_PLANT, 3, CHK_GAP),
  E2(flat_inverse, K_F, K_PLANT, 3, CHK_GAP | CHK_DOMAIN),
  E2(h_p, K_X, K_PLANT, 2, CHK_GAP),
  E2(ref_bezier, K_T, K_BEZIER, 4, 0),
  E2(ref_sine, K_T, K_SINE, 4, 0),
  E4(nested, K_X, K_REF, K_PLANT, K_NESTED, 1, CHK_GAP | CHK_LOW_GAIN),
  E4(sliding, K_X, K_REF, K_PLANT, K_SLIDING, 1, CHK_GAP | CHK_LOW_GAIN),
  E4(nested_lyapunov, K_X, K_REF, K_PLANT, K_NESTED, 11, CHK_GAP | CHK_LOW_GAIN),
  E4(sliding_surface, K_X, K_REF, K_PLANT, K_SLIDING, 2, CHK_GAP | CHK_LOW_GAIN),
  /* fused RK4 stages: x, ref, plant, plant_ctrl (a second K_PLANT), gains, umax */
  E6(stage_nested, K_X, K_REF, K_PLANT, K_PLANT, K_NESTED, K_UMAX, 4,
     CHK_GAP | CHK_LOW_GAIN | CHK_LIMIT),
  E6(stage_sliding, K_X, K_REF, K_PLANT, K_PLANT, K_SLIDING, K_UMAX, 4,
     CHK_GAP | CHK_LOW_GAIN | CHK_LIMIT),
};
#undef E2
#undef E3
#undef E4
#undef E6

/* one call on exact-size heap copies of the inputs (so that any read past a
 * documented length is an AddressSanitizer report); in[i] == NULL passes NULL.
 * out_null passes NULL for out. The output buffer is filled with SENTINEL. */
static int SFX(call)(const struct SFX(desc) *d, REAL *const in[MAXARG], int out_null,
                     REAL *out)
{
  REAL *buf[MAXARG] = {0, 0, 0, 0, 0, 0};
  REAL *o = NULL;
  int i, j, s = -1;
  for (i = 0; i < d->nin; ++i) {
    if (in[i] != NULL) {
      const int n = kind_len[d->kinds[i]];
      buf[i] = (REAL *)xmalloc((size_t)n * sizeof(REAL));
      for (j = 0; j < n; ++j) {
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
  if (d->nin == 2) {
    s = d->f2(buf[0], buf[1], o);
  } else if (d->nin == 3) {
    s = d->f3(buf[0], buf[1], buf[2], o);
  } else if (d->nin == 4) {
    s = d->f4(buf[0], buf[1], buf[2], buf[3], o);
  } else {
    s = d->f6(buf[0], buf[1], buf[2], buf[3], buf[4], buf[5], o);
  }
  for (j = 0; o != NULL && j < d->nout; ++j) {
    out[j] = o[j];
  }
  free(o);
  for (i = 0; i < MAXARG; ++i) {
    free(buf[i]);
  }
  return s;
}

static void SFX(base)(const struct SFX(desc) *d, REAL store[MAXARG][MAXLEN], REAL *in[MAXARG])
{
  int i, j;
  for (i = 0; i < MAXARG; ++i) {
    in[i] = NULL;
    if (i < d->nin) {
      for (j = 0; j < kind_len[d->kinds[i]]; ++j) {
        store[i][j] = (REAL)kind_valid[d->kinds[i]][j];
      }
      in[i] = store[i];
    }
  }
}

/* check one call: status in range, expected status (if >= 0), outputs untouched on
 * error and finite on success */
static void SFX(expect)(const struct SFX(desc) *d, REAL *const in[MAXARG], int out_null,
                        int want, const char *what)
{
  REAL out[11];
  int j, s;
  for (j = 0; j < 11; ++j) {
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
  /* the voltage limit of the fused stages: |u| <= umax whenever umax > 0 */
  if ((d->checks & CHK_LIMIT) && s == MAGLEV_OK && in[d->nin - 1] != NULL) {
    const REAL lim = in[d->nin - 1][0];
    if (lim > (REAL)0.0 && !(fabs((double)out[d->nout - 1]) <= (double)lim)) {
      fail(PREC, d->name, what, "|u| > umax on success", s);
    }
  }
}

static void SFX(batch)(const struct SFX(desc) *d)
{
  enum { NB = 5 };
  REAL *b[MAXARG] = {0, 0, 0, 0, 0, 0};
  REAL *o;
  int st[NB], i, j, k, nbad = 0;
  long r;
  for (i = 0; i < d->nin; ++i) {
    const int n = kind_len[d->kinds[i]];
    b[i] = (REAL *)xmalloc((size_t)(NB * n) * sizeof(REAL));
    for (k = 0; k < NB; ++k) {
      for (j = 0; j < n; ++j) {
        b[i][k * n + j] = (REAL)kind_valid[d->kinds[i]][j];
      }
    }
  }
  b[0][1 * kind_len[d->kinds[0]]] = (REAL)NAN; /* row 1: non-finite */
  b[d->nin - 1][3 * kind_len[d->kinds[d->nin - 1]]] = (REAL)INFINITY; /* row 3 */
  o = (REAL *)xmalloc((size_t)(NB * d->nout) * sizeof(REAL));
#define BATCH_CALL(N, OUT, STATUS)                                                         \
  ((d->nin == 2)   ? d->b2((N), b[0], b[1], (OUT), (STATUS))                              \
   : (d->nin == 3) ? d->b3((N), b[0], b[1], b[2], (OUT), (STATUS))                        \
   : (d->nin == 4) ? d->b4((N), b[0], b[1], b[2], b[3], (OUT), (STATUS))                  \
                   : d->b6((N), b[0], b[1], b[2], b[3], b[4], b[5], (OUT), (STATUS)))
  r = BATCH_CALL(NB, o, st);
  ++n_calls;
  for (k = 0; k < NB; ++k) {
    REAL *in[MAXARG] = {0, 0, 0, 0, 0, 0};
    REAL out[11];
    int s1;
    for (i = 0; i < d->nin; ++i) {
      in[i] = &b[i][k * kind_len[d->kinds[i]]];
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
  if (BATCH_CALL(0, o, st) != 0 || BATCH_CALL(NB, o, NULL) != -1) {
    fail(PREC, d->name, "batch", "n = 0 or status = NULL mishandled", 0);
  }
  if (BATCH_CALL(NB, NULL, st) != NB) {
    fail(PREC, d->name, "batch", "out = NULL must fail every row", 0);
  }
  for (k = 0; k < NB; ++k) {
    if (st[k] != MAGLEV_ERR_NULL) {
      fail(PREC, d->name, "batch", "out = NULL row status", st[k]);
    }
  }
  n_calls += 3;
#undef BATCH_CALL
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

/* the fused RK4 stages against their parts: u = clip(controller(x, ref, plant_ctrl, gains))
 * with |u| <= umax exactly when umax > 0 (none for umax <= 0), xdot = plant_rhs(x, u, plant);
 * p (low gain) comes from plant_ctrl, not from the simulated plant. */
static void SFX(stage_checks)(const struct SFX(desc) *d)
{
  static const double limits[] = {0.0, -0.0, -1.0, -1e30, 1e30, 1e-3, 1.0, 5.0, 30.0, 1e4};
  const struct SFX(desc) *ctrl = NULL, *rhs = NULL;
  const double tol = (sizeof(REAL) == sizeof(float)) ? 1e-4 : 1e-12;
  REAL store[MAXARG][MAXLEN], cst[MAXARG][MAXLEN], rst[MAXARG][MAXLEN];
  REAL *in[MAXARG], *cin[MAXARG], *rin[MAXARG];
  REAL out[11], uc[11], xd[11];
  char what[96];
  int f, e, j, s, sc, sr;
  for (f = 0; f < NFN; ++f) {
    if (strcmp(SFX(fns)[f].name, d->name + 6) == 0) { /* "stage_nested" -> "nested" */
      ctrl = &SFX(fns)[f];
    }
    if (strcmp(SFX(fns)[f].name, "plant_rhs") == 0) {
      rhs = &SFX(fns)[f];
    }
  }
  if (ctrl == NULL || rhs == NULL) {
    fail(PREC, d->name, "stage", "controller or plant_rhs not in the table", 0);
    return;
  }
  for (e = 0; e < (int)(sizeof limits / sizeof limits[0]); ++e) {
    SFX(base)(d, store, in);
    store[3][3] = (REAL)(1.1 * kind_valid[K_PLANT][3]); /* model mismatch: m_c = 1.1 m */
    store[3][7] = (REAL)(0.9 * kind_valid[K_PLANT][7]); /* R_c = 0.9 R */
    store[5][0] = SFX(to_real)(limits[e]);
    snprintf(what, sizeof what, "umax = %g", limits[e]);
    SFX(expect)(d, in, 0, MAGLEV_OK, what);
    s = SFX(call)(d, in, 0, out);
    SFX(base)(ctrl, cst, cin); /* x, ref, plant := plant_ctrl, gains */
    for (j = 0; j < MAGLEV_NPLANT; ++j) {
      cst[2][j] = store[3][j];
    }
    sc = SFX(call)(ctrl, cin, 0, uc);
    n_calls += 2;
    if (s != MAGLEV_OK || sc != MAGLEV_OK) {
      fail(PREC, d->name, what, "stage or controller failed", s);
      continue;
    }
    if (limits[e] > 0.0 && fabs((double)uc[0]) > (double)store[5][0]) {
      if (!(out[3] == (uc[0] > (REAL)0.0 ? store[5][0] : -store[5][0]))) {
        fail(PREC, d->name, what, "u is not clipped to exactly +-umax", s);
      }
    } else if (!SFX(close)(out[3], uc[0], tol)) {
      fprintf(stderr, "  %s: stage u %.17g, controller u %.17g\n", what, (double)out[3],
              (double)uc[0]);
      fail(PREC, d->name, what, "u differs from the controller on plant_ctrl", s);
    }
    SFX(base)(rhs, rst, rin); /* x, u := the applied u, plant */
    rst[1][0] = out[3];
    sr = SFX(call)(rhs, rin, 0, xd);
    ++n_calls;
    for (j = 0; j < 3; ++j) {
      if (sr != MAGLEV_OK || !SFX(close)(out[j], xd[j], tol)) {
        fprintf(stderr, "  %s: stage xdot%d %.17g, plant_rhs %.17g\n", what, j + 1,
                (double)out[j], (double)xd[j]);
        fail(PREC, d->name, what, "xdot differs from plant_rhs(x, u, plant)", sr);
      }
    }
  }
  /* the input gain is the controller's: Ce_c ~ 0 is a low gain, Ce ~ 0 is not */
  SFX(base)(d, store, in);
  store[3][0] = (REAL)1e-30;
  SFX(expect)(d, in, 0, MAGLEV_ERR_LOW_GAIN, "plant_ctrl Ce = 1e-30");
  SFX(base)(d, store, in);
  store[2][0] = (REAL)1e-30;
  SFX(expect)(d, in, 0, MAGLEV_OK, "plant Ce = 1e-30");
  /* the same parameter vector as plant and plant_ctrl, each invalid alone */
  SFX(base)(d, store, in);
  store[3][1] = (REAL)(-0.0);
  SFX(expect)(d, in, 0, MAGLEV_ERR_PARAM, "plant_ctrl J = -0");
}

static void SFX(run_all)(void)
{
  static const double nonfinite[3] = {0.0, 0.0, 0.0};
  static const double extremes[] = {HUGE_FINITE, -HUGE_FINITE, 1e-300, -1e-300, 1e30, -1e30,
                                    1e-30, 4.9e-324, -0.0, 0.0, 1e15, 7.0e4};
  int f, i, j, e;
  (void)nonfinite;
  for (f = 0; f < NFN; ++f) {
    const struct SFX(desc) *d = &SFX(fns)[f];
    REAL store[MAXARG][MAXLEN];
    REAL *in[MAXARG];
    char what[96];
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
      for (j = 0; j < kind_len[d->kinds[i]]; ++j) {
        for (e = 0; e < 3; ++e) {
          SFX(base)(d, store, in);
          store[i][j] = (e == 0) ? (REAL)NAN : (e == 1) ? (REAL)INFINITY : (REAL)(-INFINITY);
          snprintf(what, sizeof what, "non-finite arg %d[%d] (%d)", i, j, e);
          SFX(expect)(d, in, 0, MAGLEV_ERR_NONFINITE, what);
        }
      }
    }
    /* invalid parameters */
    for (i = 0; i < d->nin; ++i) {
      const int k = d->kinds[i];
      if (k == K_PLANT || k == K_NESTED || k == K_SLIDING) {
        for (j = 0; j < kind_len[k]; ++j) {
          for (e = 0; e < 2; ++e) {
            SFX(base)(d, store, in);
            store[i][j] = (e == 0) ? (REAL)0.0 : (REAL)(-1.0);
            snprintf(what, sizeof what, "invalid parameter %d[%d] = %d", i, j, -e);
            SFX(expect)(d, in, 0, MAGLEV_ERR_PARAM, what);
          }
        }
      }
      if (k == K_NESTED) { /* alpha K < 2 beta */
        SFX(base)(d, store, in);
        store[i][1] = (REAL)2.9;
        SFX(expect)(d, in, 0, MAGLEV_ERR_PARAM, "alpha K < 2 beta");
      }
      if (k == K_BEZIER) { /* t_f <= t_i */
        SFX(base)(d, store, in);
        store[i][3] = store[i][2];
        SFX(expect)(d, in, 0, MAGLEV_ERR_PARAM, "t_f = t_i");
        store[i][3] = (REAL)(-1.0);
        SFX(expect)(d, in, 0, MAGLEV_ERR_PARAM, "t_f < t_i");
      }
    }
    /* singular states */
    if (d->checks & CHK_GAP) {
      static const double gaps[4] = {0.0, -0.0, 3.14159265358979323846, 1e-7};
      for (e = 0; e < 4; ++e) {
        SFX(base)(d, store, in);
        store[0][0] = (REAL)gaps[e];
        snprintf(what, sizeof what, "singular angle %g", gaps[e]);
        SFX(expect)(d, in, 0, MAGLEV_ERR_SINGULAR, what);
      }
    }
    if (d->checks & CHK_LOW_GAIN) {
      SFX(base)(d, store, in);
      store[0][2] = (REAL)0.0;
      SFX(expect)(d, in, 0, MAGLEV_ERR_LOW_GAIN, "zero current");
      store[0][2] = (REAL)1e-30;
      SFX(expect)(d, in, 0, MAGLEV_ERR_LOW_GAIN, "current 1e-30");
    }
    if (d->checks & CHK_DOMAIN) {
      SFX(base)(d, store, in);
      store[0][2] = (REAL)(-100.0);
      SFX(expect)(d, in, 0, MAGLEV_ERR_DOMAIN, "no real current");
    }
    if (d->checks & CHK_LIMIT) {
      SFX(stage_checks)(d);
    }
    /* extreme finite values in every element: any status, but the contract holds */
    for (i = 0; i < d->nin; ++i) {
      for (j = 0; j < kind_len[d->kinds[i]]; ++j) {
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
        for (j = 0; j < kind_len[d->kinds[i]]; ++j) {
          if (rnd() < 0.5) {
            store[i][j] = SFX(to_real)(random_value());
          }
        }
      }
      SFX(expect)(d, in, 0, -1, "random");
    }
    SFX(batch)(d);
  }
}

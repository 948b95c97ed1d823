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
  int kinds[4];
  int nout;
  int checks; /* CHK_* bits */
  SFX(fn2) f2;
  SFX(fn3) f3;
  SFX(fn4) f4;
  SFX(bn2) b2;
  SFX(bn3) b3;
  SFX(bn4) b4;
};

static const struct SFX(desc) SFX(fns)[NFN] = {
  {"plant_rhs", 3, {K_X, K_U, K_PLANT, -1}, 3, CHK_GAP, 0, API(plant_rhs), 0, 0,
   API(plant_rhs_batch), 0},
  {"flat_map", 2, {K_X, K_PLANT, -1, -1}, 3, CHK_GAP, API(flat_map), 0, 0, API(flat_map_batch),
   0, 0},
  {"flat_inverse", 2, {K_F, K_PLANT, -1, -1}, 3, CHK_GAP | CHK_DOMAIN, API(flat_inverse), 0, 0,
   API(flat_inverse_batch), 0, 0},
  {"h_p", 2, {K_X, K_PLANT, -1, -1}, 2, CHK_GAP, API(h_p), 0, 0, API(h_p_batch), 0, 0},
  {"ref_bezier", 2, {K_T, K_BEZIER, -1, -1}, 4, 0, API(ref_bezier), 0, 0, API(ref_bezier_batch),
   0, 0},
  {"ref_sine", 2, {K_T, K_SINE, -1, -1}, 4, 0, API(ref_sine), 0, 0, API(ref_sine_batch), 0, 0},
  {"nested", 4, {K_X, K_REF, K_PLANT, K_NESTED}, 1, CHK_GAP | CHK_LOW_GAIN, 0, 0, API(nested),
   0, 0, API(nested_batch)},
  {"sliding", 4, {K_X, K_REF, K_PLANT, K_SLIDING}, 1, CHK_GAP | CHK_LOW_GAIN, 0, 0,
   API(sliding), 0, 0, API(sliding_batch)},
  {"nested_lyapunov", 4, {K_X, K_REF, K_PLANT, K_NESTED}, 11, CHK_GAP | CHK_LOW_GAIN, 0, 0,
   API(nested_lyapunov), 0, 0, API(nested_lyapunov_batch)},
  {"sliding_surface", 4, {K_X, K_REF, K_PLANT, K_SLIDING}, 2, CHK_GAP | CHK_LOW_GAIN, 0, 0,
   API(sliding_surface), 0, 0, API(sliding_surface_batch)},
};

/* one call on exact-size heap copies of the inputs (so that any read past a
 * documented length is an AddressSanitizer report); in[i] == NULL passes NULL.
 * out_null passes NULL for out. The output buffer is filled with SENTINEL. */
static int SFX(call)(const struct SFX(desc) *d, REAL *const in[4], int out_null, REAL *out)
{
  REAL *buf[4] = {0, 0, 0, 0};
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
  } else {
    s = d->f4(buf[0], buf[1], buf[2], buf[3], o);
  }
  for (j = 0; o != NULL && j < d->nout; ++j) {
    out[j] = o[j];
  }
  free(o);
  for (i = 0; i < 4; ++i) {
    free(buf[i]);
  }
  return s;
}

static void SFX(base)(const struct SFX(desc) *d, REAL store[4][MAXLEN], REAL *in[4])
{
  int i, j;
  for (i = 0; i < 4; ++i) {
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
static void SFX(expect)(const struct SFX(desc) *d, REAL *const in[4], int out_null, int want,
                        const char *what)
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
}

static void SFX(batch)(const struct SFX(desc) *d)
{
  enum { NB = 5 };
  REAL *b[4] = {0, 0, 0, 0};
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
                   : d->b4((N), b[0], b[1], b[2], b[3], (OUT), (STATUS)))
  r = BATCH_CALL(NB, o, st);
  ++n_calls;
  for (k = 0; k < NB; ++k) {
    REAL *in[4] = {0, 0, 0, 0};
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

static void SFX(run_all)(void)
{
  static const double nonfinite[3] = {0.0, 0.0, 0.0};
  static const double extremes[] = {HUGE_FINITE, -HUGE_FINITE, 1e-300, -1e-300, 1e30, -1e30,
                                    1e-30, 4.9e-324, -0.0, 0.0, 1e15, 7.0e4};
  int f, i, j, e;
  (void)nonfinite;
  for (f = 0; f < NFN; ++f) {
    const struct SFX(desc) *d = &SFX(fns)[f];
    REAL store[4][MAXLEN];
    REAL *in[4];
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

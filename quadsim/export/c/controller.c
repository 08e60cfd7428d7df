/* The exported controller's algorithm (quadsim.export.law gives the mathematics). quadsim export writes the
 * design's constant data above this text and the dimensions into quadsim_controller.h.
 *
 * State order: [x, xdot, y, ydot, z, zdot, phi, phidot, theta, thetadot, psi, psidot] (m, m/s, rad, rad/s; world
 * frame z up, ZYX Euler angles). Wrench: [T, tau_x, tau_y, tau_z] (N, N m, body axes). */

#define QS_X 0
#define QS_Y 2
#define QS_XDOT 1
#define QS_YDOT 3
#define QS_PHI 6
#define QS_PHIDOT 7
#define QS_THETA 8
#define QS_THETADOT 9
#define QS_PSI 10

#if QS_FLOAT32
#define QS_SIN sinf
#define QS_COS cosf
#define QS_FMOD fmodf
#else
#define QS_SIN sin
#define QS_COS cos
#define QS_FMOD fmod
#endif

static const qs_real QS_PI_ = (qs_real)3.141592653589793;
static const qs_real QS_TWO_PI_ = (qs_real)6.283185307179586;

/* a - b wrapped into [-pi, pi) (rad) */
static qs_real qs_yaw_difference(qs_real a, qs_real b)
{
    qs_real r = QS_FMOD(a - b + QS_PI_, QS_TWO_PI_);
    if (r < 0) r += QS_TWO_PI_;
    return r - QS_PI_;
}

/* (p, q) turned by the angle whose cosine and sine are c, s */
static void qs_turn(qs_real *p, qs_real *q, qs_real c, qs_real s)
{
    qs_real a = *p, b = *q;
    *p = c * a - s * b;
    *q = s * a + c * b;
}

/* a tilt pair's vector is (v[a], -v[b]): (theta, -phi) and (thetadot, -phidot) */
static void qs_turn_tilt(qs_real *v, int a, int b, qs_real c, qs_real s)
{
    qs_real q = -v[b];
    qs_turn(&v[a], &q, c, s);
    v[b] = -q;
}

/* the heading form of a state whose world vectors turn by (cw, sw) and whose tilt vectors turn by (ct, st) */
static void qs_state_heading_form(qs_real *v, qs_real cw, qs_real sw, int tilt, qs_real ct, qs_real st)
{
    qs_turn(&v[QS_X], &v[QS_Y], cw, sw);
    qs_turn(&v[QS_XDOT], &v[QS_YDOT], cw, sw);
    if (tilt) {
        qs_turn_tilt(v, QS_THETA, QS_PHI, ct, st);
        qs_turn_tilt(v, QS_THETADOT, QS_PHIDOT, ct, st);
    }
}

/* a wrench's torque vector (tau_y / Jy, -tau_x / Jx) turned by (c, s) */
static void qs_wrench_heading_form(qs_real *u, qs_real c, qs_real s)
{
    qs_real p = u[2] / (qs_real)QS_JY, q = -u[1] / (qs_real)QS_JX;
    qs_turn(&p, &q, c, s);
    u[2] = p * (qs_real)QS_JY;
    u[1] = -q * (qs_real)QS_JX;
}

/* out (rows) += M (rows x cols, row-major) v */
static void qs_gemv(qs_real *out, const qs_real *M, const qs_real *v, int rows, int cols)
{
    for (int i = 0; i < rows; ++i) {
        qs_real acc = 0;
        const qs_real *row = M + (long)i * cols;
        for (int k = 0; k < cols; ++k) acc += row[k] * v[k];
        out[i] += acc;
    }
}

/* out (rows) += M v for M stored by rows, its nonzero entries only: values V, their columns C, and row i's entries
 * at [R[i], R[i + 1]) (the same sums as the dense product, in the same order, less the exact zeros) */
static void qs_spmv(qs_real *out, const qs_real *V, const unsigned short *C, const int *R, const qs_real *v, int rows)
{
    for (int i = 0; i < rows; ++i) {
        qs_real acc = 0;
        for (int p = R[i]; p < R[i + 1]; ++p) acc += V[p] * v[C[p]];
        out[i] += acc;
    }
}

#define QS_SPMV(out, M, v, rows) qs_spmv(out, M##_V, M##_C, M##_R, v, rows)

/* The law's frame at this update: the heading psi_h (cos, sin) and the tilt turn of the vehicle's own state. */
typedef struct {
    qs_real c, s;     /* cos, sin of psi_h */
    qs_real ct, st;   /* the vehicle's tilt turned by own psi - psi_h */
} qs_frame;

static qs_frame qs_law_frame(qs_real own_psi, qs_real reference_psi)
{
    qs_frame f = {1, 0, 1, 0};
#if QS_FRAME == QS_FRAME_MEASURED
    (void)reference_psi;
    f.c = QS_COS(own_psi);
    f.s = QS_SIN(own_psi);
#elif QS_FRAME == QS_FRAME_REFERENCE
    f.c = QS_COS(reference_psi);
    f.s = QS_SIN(reference_psi);
    f.ct = QS_COS(own_psi - reference_psi);
    f.st = QS_SIN(own_psi - reference_psi);
#else
    (void)own_psi;
    (void)reference_psi;
#endif
    return f;
}

/* x0 (12): the state with its free entries on the current reference, its yaw within pi of the reference's, in
 * the law's heading form */
static void qs_current_state(qs_real *x0, const qs_real *x_hat, const qs_real *x_ref0, qs_frame f)
{
    for (int i = 0; i < QS_NX; ++i) x0[i] = x_hat[i];
    x0[QS_PSI] = x_ref0[QS_PSI] + qs_yaw_difference(x_hat[QS_PSI], x_ref0[QS_PSI]);
    for (int i = 0; i < QS_NFREE; ++i) x0[qs_free[i]] = x_ref0[qs_free[i]];
#if QS_FRAME != QS_FRAME_WORLD
    qs_state_heading_form(x0, f.c, -f.s, QS_FRAME == QS_FRAME_REFERENCE, f.ct, f.st);
#else
    (void)f;
#endif
}

/* a reference row (state, then wrench) in the law's heading form: its tilt and torque turned by psi_ref - psi_h */
static void qs_reference_heading_form(qs_real *x, qs_real *u, const qs_real *x_ref, const qs_real *u_ref,
                                      qs_frame f)
{
    for (int i = 0; i < QS_NX; ++i) if (x) x[i] = x_ref[i];
    for (int i = 0; i < QS_NU; ++i) if (u) u[i] = u_ref[i];
#if QS_FRAME != QS_FRAME_WORLD
    qs_real cr = QS_COS(x_ref[QS_PSI]), sr = QS_SIN(x_ref[QS_PSI]);
    qs_real ct = cr * f.c + sr * f.s, st = sr * f.c - cr * f.s;  /* cos, sin of psi_ref - psi_h */
    if (x) qs_state_heading_form(x, f.c, -f.s, 1, ct, st);
    if (u) qs_wrench_heading_form(u, ct, st);
#else
    (void)f;
#endif
}

#if QS_HAS_FILTER
/* the world vectors of a filter state turned by (c, s) */
static void qs_filter_turn(qs_real *v, qs_real c, qs_real s)
{
    for (int i = 0; i < QS_NPAIRS; ++i) qs_turn(&v[qs_pairs[2 * i]], &v[qs_pairs[2 * i + 1]], c, s);
}

/* the posterior from the prior and a measurement, in the frame of the prior's yaw */
static void qs_filter_correct(qs_state *st, const qs_real *y)
{
    qs_real innovation[QS_NE > QS_NM ? QS_NE : QS_NM], correction[QS_NE];
    for (int r = 0; r < QS_NM; ++r) innovation[r] = y[qs_measured[r]] - st->prior[qs_measured[r]];
    if (QS_PSI_ROW >= 0) innovation[QS_PSI_ROW] = qs_yaw_difference(innovation[QS_PSI_ROW], 0);
    qs_real c = QS_COS(st->prior[QS_PSI]), s = QS_SIN(st->prior[QS_PSI]);
    for (int i = 0; i < QS_NPAIRS_MEASURED; ++i)
        qs_turn(&innovation[qs_measured_pairs[2 * i]], &innovation[qs_measured_pairs[2 * i + 1]], c, -s);
    for (int i = 0; i < QS_NE; ++i) correction[i] = 0;
    QS_SPMV(correction, QS_FL, innovation, QS_NE);
    qs_filter_turn(correction, c, s);
    for (int i = 0; i < QS_NE; ++i) st->estimate[i] = st->prior[i] + correction[i];
}

/* the prior of the next update from the posterior and the wrench applied, in the frame of the posterior's yaw */
static void qs_filter_predict(qs_state *st, const qs_real *u)
{
    qs_real x[QS_NE];
    qs_real c = QS_COS(st->estimate[QS_PSI]), s = QS_SIN(st->estimate[QS_PSI]);
    for (int i = 0; i < QS_NE; ++i) x[i] = st->estimate[i];
    qs_filter_turn(x, c, -s);
    for (int i = 0; i < QS_NE; ++i) st->prior[i] = QS_FC[i];
    QS_SPMV(st->prior, QS_FA, x, QS_NE);
    QS_SPMV(st->prior, QS_FB, u, QS_NE);
    qs_filter_turn(st->prior, c, s);
}
#endif

#if QS_HAS_LAW
/* the preview law: u = c0 - K h(x0) + GX [h(xr_0); ..] + GU [h(ur_0); ..] */
static void qs_preview_law(const qs_real *x_hat, const qs_real x_ref[][QS_NX], const qs_real u_ref[][QS_NU],
                           qs_real *u)
{
    qs_frame f = qs_law_frame(x_hat[QS_PSI], x_ref[0][QS_PSI]);
    qs_real x0[QS_NX], window_x[QS_ROWS_X * QS_NX], window_u[QS_ROWS_U * QS_NU];
    qs_current_state(x0, x_hat, x_ref[0], f);
    for (int i = 0; i < QS_NX; ++i) x0[i] = -x0[i];
    for (int k = 0; k < QS_ROWS_X || k < QS_ROWS_U; ++k)  /* each row's heading form once, state and wrench */
        qs_reference_heading_form(k < QS_ROWS_X ? window_x + k * QS_NX : 0, k < QS_ROWS_U ? window_u + k * QS_NU : 0,
                                  x_ref[k], u_ref[k], f);
    for (int i = 0; i < QS_NU; ++i) u[i] = QS_C0[i];
    qs_gemv(u, QS_K, x0, QS_NU, QS_NX);
    QS_SPMV(u, QS_GX, window_x, QS_NU);
    QS_SPMV(u, QS_GU, window_u, QS_NU);
}
#endif

#if QS_HAS_MPC
/* DAQP's setup allocates its workspace; in the export it allocates from the arena inside qs_state, once, in
 * qs_init (DAQP's sources are built with malloc, calloc and free renamed to these three). */
static unsigned char *qs_arena_next, *qs_arena_end;

void *qs_daqp_malloc(size_t bytes)
{
    size_t rounded = (bytes + 15u) & ~(size_t)15u;
    if (!qs_arena_next || (size_t)(qs_arena_end - qs_arena_next) < rounded) return 0;
    void *p = qs_arena_next;
    qs_arena_next += rounded;
    return p;
}

void *qs_daqp_calloc(size_t count, size_t size)
{
    unsigned char *p = qs_daqp_malloc(count * size);
    if (p) memset(p, 0, count * size);
    return p;
}

void qs_daqp_free(void *p)
{
    (void)p;  /* the arena is the state's own: nothing to give back */
}

static qs_real qs_clip(qs_real f)
{
    return f < (qs_real)QS_TMIN ? (qs_real)QS_TMIN : (f > (qs_real)QS_TMAX ? (qs_real)QS_TMAX : f);
}

/* wrench (4) = mixer @ clip(thrusts) */
static void qs_wrench_of(qs_real *u, const qs_real *thrusts)
{
    qs_real clipped[QS_NU];
    for (int i = 0; i < QS_NU; ++i) {
        clipped[i] = qs_clip(thrusts[i]);
        u[i] = 0;
    }
    qs_gemv(u, QS_MIX, clipped, QS_NU, QS_NU);
}

static int qs_mpc_setup(qs_state *st)
{
    const int n = QS_NQ + 1, m = QS_NQ + 1 + 2 * QS_KS;
    for (int i = 0; i < m; ++i) {
        st->bu[i] = i < QS_NQ ? (qs_real)QS_TMAX : (qs_real)QS_INF;
        st->bl[i] = i < QS_NQ ? (qs_real)QS_TMIN : (i == QS_NQ ? 0 : -(qs_real)QS_INF);
        st->sense[i] = 0;
    }
    for (int i = 0; i < n; ++i) st->f[i] = 0;
    st->problem.n = n;
    st->problem.m = m;
    st->problem.ms = n;
    st->problem.H = (c_float *)QS_H;  /* DAQP reads H and A, it does not write them */
    st->problem.f = st->f;
    st->problem.A = (c_float *)QS_A;
    st->problem.bupper = st->bu;
    st->problem.blower = st->bl;
    st->problem.sense = st->sense;
    st->problem.break_points = 0;
    st->problem.nh = 0;
    st->problem.problem_type = 0;
    memset(&st->work, 0, sizeof st->work);
    qs_arena_next = st->arena.bytes;
    qs_arena_end = st->arena.bytes + sizeof st->arena.bytes;
    c_float setup_time = 0;
    int flag = setup_daqp(&st->problem, &st->work, &setup_time);
    st->arena_used = (long)(qs_arena_next - st->arena.bytes);
    qs_arena_next = qs_arena_end = 0;
    if (flag < 0) return flag;
    st->work.settings->eps_prox = 0;  /* H is positive definite: no proximal regularisation (as the Python MPC) */
    return 0;
}

/* the constrained MPC's command from the posterior estimate est ([x (12), d (6)]) */
static void qs_mpc(qs_state *st, const qs_real *est, const qs_real x_ref[][QS_NX], const qs_real u_ref[][QS_NU],
                   qs_real *u)
{
    const qs_real mid = (qs_real)0.5 * ((qs_real)QS_TMAX + (qs_real)QS_TMIN);
    const qs_real half = (qs_real)0.5 * ((qs_real)QS_TMAX - (qs_real)QS_TMIN);
    qs_frame f = qs_law_frame(est[QS_PSI], x_ref[0][QS_PSI]);
    qs_real v[QS_NV], w[QS_NQ + QS_KS];
    qs_real *d = v + QS_NX + QS_N * (QS_NX + QS_NU);
    qs_current_state(v, est, x_ref[0], f);
    for (int k = 0; k <= QS_N; ++k)  /* states x_1..x_N, wrenches u_0..u_N-1 */
        qs_reference_heading_form(k >= 1 ? v + k * QS_NX : 0, k < QS_N ? v + QS_NX + QS_N * QS_NX + k * QS_NU : 0,
                                  x_ref[k], u_ref[k], f);
    for (int i = 0; i < 6; ++i) d[i] = est[QS_NX + i];
#if QS_FRAME != QS_FRAME_WORLD
    qs_turn(&d[0], &d[1], f.c, -f.s);  /* the force is a world vector; the torque is the body's */
#endif
    v[QS_NV - 1] = 1;
    for (int i = 0; i < QS_NQ + QS_KS; ++i) w[i] = 0;
    QS_SPMV(w, QS_W, v, QS_NQ + QS_KS);
    const qs_real *free_response = w + QS_NQ;
#if QS_EXPLICIT
    {   /* nothing binds: the QP's minimiser in closed form */
        qs_real z[QS_NQ], soft[QS_KS];
        int inside = 1;
        for (int i = 0; i < QS_NQ; ++i) z[i] = 0;
        qs_gemv(z, QS_Z, w, QS_NQ, QS_NQ);
        for (int i = 0; i < QS_KS; ++i) soft[i] = free_response[i];
        QS_SPMV(soft, QS_GAMMA, z, QS_KS);
        for (int i = 0; i < QS_NQ && inside; ++i) {
            qs_real r = (z[i] - mid) / half;
            inside = r <= 1 && r >= -1;
        }
        for (int i = 0; i < QS_KS && inside; ++i) {
            qs_real r = soft[i] / QS_LIMITS[i];
            inside = r <= 1 && r >= -1;
        }
        if (inside) {
            for (int i = 0; i < QS_NQ; ++i) st->plan[i] = (z[i] - mid) / half;
            st->has_plan = 1;
            st->plan_age = 0;
            for (int i = 0; i < QS_NU; ++i) u[i] = 0;
            qs_gemv(u, QS_MIX, z, QS_NU, QS_NU);
            return;
        }
    }
#endif
    for (int i = 0; i < QS_NQ; ++i) st->f[i] = w[i];
    st->f[QS_NQ] = (qs_real)QS_SLACK_LINEAR;
    for (int i = 0; i < QS_KS; ++i) {
        st->bu[QS_NQ + 1 + i] = QS_LIMITS[i] - free_response[i];
        st->bl[QS_NQ + 1 + QS_KS + i] = -QS_LIMITS[i] - free_response[i];
    }
    DAQPResult result;
    memset(&result, 0, sizeof result);
    result.x = st->z;
    result.lam = st->lam;
    int flag = daqp_update_ldp(DAQP_UPDATE_v | DAQP_UPDATE_d, &st->work, &st->problem);
    if (flag >= 0) {
        daqp_solve(&result, &st->work);
        flag = result.exitflag;
    }
    if (flag >= 1) {
        for (int i = 0; i < QS_NQ; ++i) st->plan[i] = (st->z[i] - mid) / half;
        st->has_plan = 1;
        st->plan_age = 0;
        qs_wrench_of(u, st->z);
        return;
    }
    st->fallbacks += 1;
    st->plan_age += 1;
    if (st->has_plan && st->plan_age < QS_N) {  /* the previous plan, shifted by the steps since it was made */
        qs_real planned[QS_NU];
        for (int i = 0; i < QS_NU; ++i) planned[i] = st->plan[QS_NU * st->plan_age + i] * half + mid;
        qs_wrench_of(u, planned);
        return;
    }
    st->lqr_fallbacks += 1;  /* no plan left: the DLQR law about the shifted reference */
    st->has_plan = 0;
    qs_real xr0[QS_NX], ur0[QS_NU], shift[QS_NX + QS_NU], error[QS_NX];
    qs_reference_heading_form(xr0, ur0, x_ref[0], u_ref[0], f);
    for (int i = 0; i < QS_NX + QS_NU; ++i) shift[i] = 0;
    qs_gemv(shift, QS_SHIFT, d, QS_NX + QS_NU, 6);
    for (int i = 0; i < QS_NX; ++i) error[i] = -(v[i] - xr0[i] - shift[i]);
    for (int i = 0; i < QS_NU; ++i) u[i] = ur0[i] + shift[QS_NX + i];
    qs_gemv(u, QS_KLQR, error, QS_NU, QS_NX);
}
#endif

int qs_init(qs_state *st, const qs_real x0[QS_NX])
{
    memset(st, 0, sizeof *st);
#if QS_HAS_FILTER
    for (int i = 0; i < QS_NX; ++i) st->prior[i] = x0[i];
    for (int i = 0; i < QS_NE; ++i) st->estimate[i] = st->prior[i];
#else
    for (int i = 0; i < QS_NX; ++i) st->estimate[i] = x0[i];
#endif
#if QS_HAS_MPC
    return qs_mpc_setup(st);
#else
    return 0;
#endif
}

int qs_update(qs_state *st, const qs_real y[QS_NX], const qs_real x_ref[][QS_NX], const qs_real u_ref[][QS_NU],
              qs_real u[QS_NU])
{
#if QS_HAS_FILTER
    qs_filter_correct(st, y);
    const qs_real *x_hat = st->estimate;
#else
    const qs_real *x_hat = y;
#endif
#if QS_HAS_MPC
    qs_mpc(st, x_hat, x_ref, u_ref, u);
#else
    qs_preview_law(x_hat, x_ref, u_ref, u);
#endif
#if QS_HAS_FILTER
    qs_filter_predict(st, u);
#endif
    return 0;
}

/* For bindings (quadsim flies an export through ctypes): the state's size, and the MPC's counters
 * (0: updates that fell back, 1: of those, to the DLQR law, 2: bytes of arena DAQP's setup took). */
long qs_state_bytes(void)
{
    return (long)sizeof(qs_state);
}

long qs_counter(const qs_state *st, int which)
{
#if QS_HAS_MPC
    return which == 0 ? st->fallbacks : (which == 1 ? st->lqr_fallbacks : st->arena_used);
#else
    (void)st;
    (void)which;
    return 0;
#endif
}

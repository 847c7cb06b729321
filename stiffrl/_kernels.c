/*
 * stiffrl._kernels: the float arithmetic of the 1 kHz loop, compiled.
 *
 * Each function here is a literal transcription of a pure-Python reference in the package (named
 * beside it): the same IEEE-754 double operations in the same order, the same libm calls (cos,
 * sin, sqrt, atan2), built with -ffp-contract=off so that no fused multiply-add changes a rounding.
 * The results are therefore bit-identical to the Python references, which stay in the package as the
 * fallback (no compiler, or STIFFRL_PURE_PYTHON=1) and as the specification the tests compare
 * against (tests/test_kernels.py). Nothing here calls pybullet, numpy or LAPACK.
 *
 * Inputs are sequences of floats (tuples, lists) or C-contiguous float64 buffers (numpy arrays);
 * outputs go to writable float64 buffers the caller owns, or come back as tuples.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

/* ------------------------------------------------------------------------------ helpers */

/* Read exactly n doubles from a float64 buffer or a sequence of numbers. 0 on success. */
static int read_doubles(PyObject *obj, double *out, Py_ssize_t n, const char *what) {
    if (PyObject_CheckBuffer(obj) && !PyTuple_Check(obj) && !PyList_Check(obj)) {
        Py_buffer view;
        if (PyObject_GetBuffer(obj, &view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) == 0) {
            int ok = view.format != NULL && strcmp(view.format, "d") == 0 &&
                     view.len == (Py_ssize_t)(n * sizeof(double));
            if (ok) memcpy(out, view.buf, n * sizeof(double));
            PyBuffer_Release(&view);
            if (ok) return 0;
        } else {
            PyErr_Clear();
        }
    }
    PyObject *seq = PySequence_Fast(obj, what);
    if (seq == NULL) return -1;
    if (PySequence_Fast_GET_SIZE(seq) != n) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd numbers, got %zd", what, n,
                     PySequence_Fast_GET_SIZE(seq));
        Py_DECREF(seq);
        return -1;
    }
    PyObject **items = PySequence_Fast_ITEMS(seq);
    for (Py_ssize_t i = 0; i < n; i++) {
        double v = PyFloat_AsDouble(items[i]);
        if (v == -1.0 && PyErr_Occurred()) {
            Py_DECREF(seq);
            return -1;
        }
        out[i] = v;
    }
    Py_DECREF(seq);
    return 0;
}

/* A writable, C-contiguous float64 buffer of exactly n doubles. */
static int get_out(PyObject *obj, Py_buffer *view, Py_ssize_t n, const char *what) {
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | PyBUF_WRITABLE) != 0) return -1;
    if (view->format == NULL || strcmp(view->format, "d") != 0 ||
        view->len != (Py_ssize_t)(n * sizeof(double))) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_ValueError, "%s: expected a writable float64 buffer of %zd", what, n);
        return -1;
    }
    return 0;
}

static PyObject *tuple_of(const double *v, Py_ssize_t n) {
    PyObject *t = PyTuple_New(n);
    if (t == NULL) return NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *f = PyFloat_FromDouble(v[i]);
        if (f == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, i, f);
    }
    return t;
}

#define CHECK_NARGS(name, k)                                                              \
    if (nargs != (k)) {                                                                   \
        PyErr_Format(PyExc_TypeError, name "() takes %d arguments (%zd given)", (k), nargs); \
        return NULL;                                                                      \
    }

/* ------------------------------------------------------------------------ kinematics */
/* Reference: stiffrl.control.kinematics.SerialChain._kinematics. */

enum { KIND_IDENTITY = 0, KIND_ROT_X = 1, KIND_GENERAL = 2 };
#define MAX_JOINTS 16

/* kinematics(first, links, q, out, want_jac): out = [J column-major (6n), pose (12)] with the
 * Jacobian, or [pose (12)] without. first: 12 floats; links: n tuples (kind, tx, ty, tz, f00..f22). */
static PyObject *k_kinematics(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    CHECK_NARGS("kinematics", 5);
    double first[12];
    if (read_doubles(args[0], first, 12, "first") < 0) return NULL;
    PyObject *links = args[1];
    if (!PyTuple_Check(links)) {
        PyErr_SetString(PyExc_TypeError, "links: expected a tuple");
        return NULL;
    }
    Py_ssize_t n = PyTuple_GET_SIZE(links);
    if (n < 1 || n > MAX_JOINTS) {
        PyErr_SetString(PyExc_ValueError, "links: 1 to 16 joints");
        return NULL;
    }
    double q[MAX_JOINTS];
    if (read_doubles(args[2], q, n, "q") < 0) return NULL;
    int want_jac = PyObject_IsTrue(args[4]);
    if (want_jac < 0) return NULL;
    Py_buffer out;
    if (get_out(args[3], &out, want_jac ? 6 * n + 12 : 12, "out") < 0) return NULL;
    double *o = (double *)out.buf;

    double px = first[0], py = first[1], pz = first[2];
    double r00 = first[3], r01 = first[4], r02 = first[5];
    double r10 = first[6], r11 = first[7], r12 = first[8];
    double r20 = first[9], r21 = first[10], r22 = first[11];
    double axes[MAX_JOINTS][6];
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *link = PyTuple_GET_ITEM(links, i);
        if (!PyTuple_Check(link) || PyTuple_GET_SIZE(link) != 13) {
            PyBuffer_Release(&out);
            PyErr_SetString(PyExc_ValueError, "links: each link is a 13-tuple");
            return NULL;
        }
        long kind = PyLong_AsLong(PyTuple_GET_ITEM(link, 0));
        double f[12];
        for (int j = 0; j < 12; j++) f[j] = PyFloat_AsDouble(PyTuple_GET_ITEM(link, j + 1));
        if (PyErr_Occurred()) {
            PyBuffer_Release(&out);
            return NULL;
        }
        double tx = f[0], ty = f[1], tz = f[2];
        double f00 = f[3], f01 = f[4], f02 = f[5], f10 = f[6], f11 = f[7], f12 = f[8];
        double f20 = f[9], f21 = f[10], f22 = f[11];
        axes[i][0] = px; axes[i][1] = py; axes[i][2] = pz;
        axes[i][3] = r02; axes[i][4] = r12; axes[i][5] = r22;
        double c = cos(q[i]), s = sin(q[i]);
        double a, b;
        a = r00 * c + r01 * s; b = r01 * c - r00 * s; r00 = a; r01 = b;
        a = r10 * c + r11 * s; b = r11 * c - r10 * s; r10 = a; r11 = b;
        a = r20 * c + r21 * s; b = r21 * c - r20 * s; r20 = a; r21 = b;
        if (tx != 0.0 || ty != 0.0 || tz != 0.0) {
            px += r00 * tx + r01 * ty + r02 * tz;
            py += r10 * tx + r11 * ty + r12 * tz;
            pz += r20 * tx + r21 * ty + r22 * tz;
        }
        if (kind == KIND_ROT_X) {
            a = r01 * f11 + r02 * f21; b = r02 * f22 + r01 * f12; r01 = a; r02 = b;
            a = r11 * f11 + r12 * f21; b = r12 * f22 + r11 * f12; r11 = a; r12 = b;
            a = r21 * f11 + r22 * f21; b = r22 * f22 + r21 * f12; r21 = a; r22 = b;
        } else if (kind == KIND_GENERAL) {
            double n0, n1, n2;
            n0 = r00 * f00 + r01 * f10 + r02 * f20;
            n1 = r00 * f01 + r01 * f11 + r02 * f21;
            n2 = r00 * f02 + r01 * f12 + r02 * f22;
            r00 = n0; r01 = n1; r02 = n2;
            n0 = r10 * f00 + r11 * f10 + r12 * f20;
            n1 = r10 * f01 + r11 * f11 + r12 * f21;
            n2 = r10 * f02 + r11 * f12 + r12 * f22;
            r10 = n0; r11 = n1; r12 = n2;
            n0 = r20 * f00 + r21 * f10 + r22 * f20;
            n1 = r20 * f01 + r21 * f11 + r22 * f21;
            n2 = r20 * f02 + r21 * f12 + r22 * f22;
            r20 = n0; r21 = n1; r22 = n2;
        }
    }
    double *pose = o;
    if (want_jac) {
        for (Py_ssize_t i = 0; i < n; i++) {
            double ox = axes[i][0], oy = axes[i][1], oz = axes[i][2];
            double zx = axes[i][3], zy = axes[i][4], zz = axes[i][5];
            double dx = px - ox, dy = py - oy, dz = pz - oz;
            double *col = o + 6 * i;
            col[0] = zy * dz - zz * dy;
            col[1] = zz * dx - zx * dz;
            col[2] = zx * dy - zy * dx;
            col[3] = zx; col[4] = zy; col[5] = zz;
        }
        pose = o + 6 * n;
    }
    pose[0] = px; pose[1] = py; pose[2] = pz;
    pose[3] = r00; pose[4] = r01; pose[5] = r02;
    pose[6] = r10; pose[7] = r11; pose[8] = r12;
    pose[9] = r20; pose[10] = r21; pose[11] = r22;
    PyBuffer_Release(&out);
    Py_RETURN_NONE;
}

/* Reference: kinematics._quat_of (Shepperd) and _rotvec_of. */
static void quat_of(const double *m, double *qo) {
    double m00 = m[0], m01 = m[1], m02 = m[2], m10 = m[3], m11 = m[4], m12 = m[5];
    double m20 = m[6], m21 = m[7], m22 = m[8];
    double tr = m00 + m11 + m22, s, x, y, z, w;
    if (tr > 0.0) {
        s = 2.0 * sqrt(tr + 1.0);
        x = (m21 - m12) / s; y = (m02 - m20) / s; z = (m10 - m01) / s; w = 0.25 * s;
    } else if (m00 >= m11 && m00 >= m22) {
        s = 2.0 * sqrt(1.0 + m00 - m11 - m22);
        x = 0.25 * s; y = (m01 + m10) / s; z = (m02 + m20) / s; w = (m21 - m12) / s;
    } else if (m11 >= m22) {
        s = 2.0 * sqrt(1.0 + m11 - m00 - m22);
        x = (m01 + m10) / s; y = 0.25 * s; z = (m12 + m21) / s; w = (m02 - m20) / s;
    } else {
        s = 2.0 * sqrt(1.0 + m22 - m00 - m11);
        x = (m02 + m20) / s; y = (m12 + m21) / s; z = 0.25 * s; w = (m10 - m01) / s;
    }
    if (w < 0.0) { x = -x; y = -y; z = -z; w = -w; }
    double nn = sqrt(x * x + y * y + z * z + w * w);
    qo[0] = x / nn; qo[1] = y / nn; qo[2] = z / nn; qo[3] = w / nn;
}

static void rotvec_of(const double *m, double *out) {
    double q[4];
    quat_of(m, q);
    double x = q[0], y = q[1], z = q[2], w = q[3];
    double nn = sqrt(x * x + y * y + z * z);
    if (nn == 0.0) { out[0] = 0.0; out[1] = 0.0; out[2] = 0.0; return; }
    double k = 2.0 * atan2(nn, w) / nn;
    out[0] = k * x; out[1] = k * y; out[2] = k * z;
}

/* pose_error(p, d, pos, rot) -> 6-tuple: (p − pos, rotvec(D Rᵀ)) for a target (p, row-major D)
 * and a pose (pos, row-major R). Reference: kinematics._pose_error_floats. */
static PyObject *k_pose_error(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    CHECK_NARGS("pose_error", 4);
    double pp[3], d[9], x[12];
    if (read_doubles(args[0], pp, 3, "p") < 0 || read_doubles(args[1], d, 9, "d") < 0 ||
        read_doubles(args[2], x, 3, "pos") < 0 || read_doubles(args[3], x + 3, 9, "rot") < 0)
        return NULL;
    double d00 = d[0], d01 = d[1], d02 = d[2], d10 = d[3], d11 = d[4], d12 = d[5];
    double d20 = d[6], d21 = d[7], d22 = d[8];
    double r00 = x[3], r01 = x[4], r02 = x[5], r10 = x[6], r11 = x[7], r12 = x[8];
    double r20 = x[9], r21 = x[10], r22 = x[11];
    double m[9] = {
        d00 * r00 + d01 * r01 + d02 * r02, d00 * r10 + d01 * r11 + d02 * r12,
        d00 * r20 + d01 * r21 + d02 * r22, d10 * r00 + d11 * r01 + d12 * r02,
        d10 * r10 + d11 * r11 + d12 * r12, d10 * r20 + d11 * r21 + d12 * r22,
        d20 * r00 + d21 * r01 + d22 * r02, d20 * r10 + d21 * r11 + d22 * r12,
        d20 * r20 + d21 * r21 + d22 * r22,
    };
    double e[6];
    e[0] = pp[0] - x[0]; e[1] = pp[1] - x[1]; e[2] = pp[2] - x[2];
    rotvec_of(m, e + 3);
    return tuple_of(e, 6);
}

/* rotvec_times(wx, wy, wz, R) -> 9-tuple. Reference: kinematics.rotvec_times_floats. */
static PyObject *k_rotvec_times(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    CHECK_NARGS("rotvec_times", 4);
    double wx = PyFloat_AsDouble(args[0]), wy = PyFloat_AsDouble(args[1]), wz = PyFloat_AsDouble(args[2]);
    if (PyErr_Occurred()) return NULL;
    double r[9];
    if (read_doubles(args[3], r, 9, "R") < 0) return NULL;
    /* _rotvec_flat */
    double th2 = wx * wx + wy * wy + wz * wz, a, b;
    if (th2 < 1e-12) {
        a = 1.0 - th2 / 6.0;
        b = 0.5 - th2 / 24.0;
    } else {
        double th = sqrt(th2);
        a = sin(th) / th;
        b = 2.0 * pow(sin(0.5 * th), 2.0) / th2; /* Python's ** calls libm pow */
    }
    double m00 = 1.0 - b * (wy * wy + wz * wz), m01 = b * wx * wy - a * wz, m02 = b * wx * wz + a * wy;
    double m10 = b * wx * wy + a * wz, m11 = 1.0 - b * (wx * wx + wz * wz), m12 = b * wy * wz - a * wx;
    double m20 = b * wx * wz - a * wy, m21 = b * wy * wz + a * wx, m22 = 1.0 - b * (wx * wx + wy * wy);
    double o[9] = {
        m00 * r[0] + m01 * r[3] + m02 * r[6], m00 * r[1] + m01 * r[4] + m02 * r[7],
        m00 * r[2] + m01 * r[5] + m02 * r[8], m10 * r[0] + m11 * r[3] + m12 * r[6],
        m10 * r[1] + m11 * r[4] + m12 * r[7], m10 * r[2] + m11 * r[5] + m12 * r[8],
        m20 * r[0] + m21 * r[3] + m22 * r[6], m20 * r[1] + m21 * r[4] + m22 * r[7],
        m20 * r[2] + m21 * r[5] + m22 * r[8],
    };
    return tuple_of(o, 9);
}

/* ------------------------------------------------------------------------ joint PD + DOB */
/* pd_dob(qc, qm, qd_cmd, qd, kp, kd, jn, gjn, limit|None, w, a, dob, tau_out, dis_out, qdd_out)
 * Reference: stiffrl.control.dob.JointPDDOB.step's loop. w (observer state, 6) is a float64
 * buffer updated in place. */
static PyObject *k_pd_dob(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    CHECK_NARGS("pd_dob", 15);
    double qc[6], qm[6], qdc[6], qd[6], kp[6], kd[6], jn[6], gjn[6], lim[6];
    if (read_doubles(args[0], qc, 6, "q_cmd") < 0 || read_doubles(args[1], qm, 6, "q") < 0 ||
        read_doubles(args[2], qdc, 6, "qd_cmd") < 0 || read_doubles(args[3], qd, 6, "qd") < 0 ||
        read_doubles(args[4], kp, 6, "kp") < 0 || read_doubles(args[5], kd, 6, "kd") < 0 ||
        read_doubles(args[6], jn, 6, "jn") < 0 || read_doubles(args[7], gjn, 6, "gjn") < 0)
        return NULL;
    int has_limit = args[8] != Py_None;
    if (has_limit && read_doubles(args[8], lim, 6, "limit") < 0) return NULL;
    double a = PyFloat_AsDouble(args[10]);
    if (a == -1.0 && PyErr_Occurred()) return NULL;
    int dob = PyObject_IsTrue(args[11]);
    if (dob < 0) return NULL;
    Py_buffer wb, tb, db, qb;
    if (get_out(args[9], &wb, 6, "w") < 0) return NULL;
    if (get_out(args[12], &tb, 6, "tau") < 0) { PyBuffer_Release(&wb); return NULL; }
    if (get_out(args[13], &db, 6, "dis") < 0) { PyBuffer_Release(&wb); PyBuffer_Release(&tb); return NULL; }
    if (get_out(args[14], &qb, 6, "qdd") < 0) {
        PyBuffer_Release(&wb); PyBuffer_Release(&tb); PyBuffer_Release(&db);
        return NULL;
    }
    double *w = (double *)wb.buf, *tau = (double *)tb.buf, *dis = (double *)db.buf, *qdd = (double *)qb.buf;
    for (int i = 0; i < 6; i++) {
        double r = (qc[i] - qm[i]) * kp[i] + (qdc[i] - qd[i]) * kd[i];
        qdd[i] = r;
        double t = jn[i] * r, gjq = 0.0, di = 0.0;
        if (dob) {
            gjq = gjn[i] * qd[i];
            di = w[i] - gjq;
            t += di;
        }
        if (has_limit) {
            /* Python's min(max(t, -l), l): max returns t unless -l > t; min returns that unless l < it */
            double lo = -lim[i];
            double m1 = (lo > t) ? lo : t;
            t = (lim[i] < m1) ? lim[i] : m1;
        }
        if (dob) w[i] += ((t + gjq) - w[i]) * a;
        dis[i] = di;
        tau[i] = t;
    }
    PyBuffer_Release(&wb); PyBuffer_Release(&tb); PyBuffer_Release(&db); PyBuffer_Release(&qb);
    Py_RETURN_NONE;
}

/* ------------------------------------------------------------------------ compliant grasp */
/* grasp(ls_pos, ls_quat, ls_lin, ls_ang, pos, quat, lin, ang, params, wrench_out, point_out)
 *   -> (force (3), torque (3)) in simulator units.
 * params: (inv_length, rest_pos (3), rest_quat (4), k_t, c_t, k_r (3), c_r (3), force_unit, torque_unit).
 * Reference: stiffrl.sim.grasp.CompliantGrasp.apply. */
static void quat_to_rot(const double *q, double *r) {
    double x = q[0], y = q[1], z = q[2], w = q[3];
    double xx = x * x, yy = y * y, zz = z * z;
    double xy = x * y, xz = x * z, yz = y * z, wx = w * x, wy = w * y, wz = w * z;
    r[0] = 1.0 - 2.0 * (yy + zz); r[1] = 2.0 * (xy - wz); r[2] = 2.0 * (xz + wy);
    r[3] = 2.0 * (xy + wz); r[4] = 1.0 - 2.0 * (xx + zz); r[5] = 2.0 * (yz - wx);
    r[6] = 2.0 * (xz - wy); r[7] = 2.0 * (yz + wx); r[8] = 1.0 - 2.0 * (xx + yy);
}

static void quat_mul(const double *a, const double *b, double *o) {
    double ax = a[0], ay = a[1], az = a[2], aw = a[3], bx = b[0], by = b[1], bz = b[2], bw = b[3];
    o[0] = aw * bx + ax * bw + ay * bz - az * by;
    o[1] = aw * by - ax * bz + ay * bw + az * bx;
    o[2] = aw * bz + ax * by - ay * bx + az * bw;
    o[3] = aw * bw - ax * bx - ay * by - az * bz;
}

static PyObject *k_grasp(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    CHECK_NARGS("grasp", 11);
    double lp[3], lq[4], lv[3], lw[3], pos[3], qp[4], lin[3], ang[3], prm[18];
    if (read_doubles(args[0], lp, 3, "ls_pos") < 0 || read_doubles(args[1], lq, 4, "ls_quat") < 0 ||
        read_doubles(args[2], lv, 3, "ls_lin") < 0 || read_doubles(args[3], lw, 3, "ls_ang") < 0 ||
        read_doubles(args[4], pos, 3, "pos") < 0 || read_doubles(args[5], qp, 4, "quat") < 0 ||
        read_doubles(args[6], lin, 3, "lin") < 0 || read_doubles(args[7], ang, 3, "ang") < 0 ||
        read_doubles(args[8], prm, 18, "params") < 0)
        return NULL;
    double inv = prm[0];
    double tx = lp[0] * inv, ty = lp[1] * inv, tz = lp[2] * inv;
    double vtx = lv[0] * inv, vty = lv[1] * inv, vtz = lv[2] * inv;
    double wtx = lw[0], wty = lw[1], wtz = lw[2];
    double rt[9];
    quat_to_rot(lq, rt);
    double rx = prm[1], ry = prm[2], rz = prm[3];
    double ax = tx + rt[0] * rx + rt[1] * ry + rt[2] * rz;
    double ay = ty + rt[3] * rx + rt[4] * ry + rt[5] * rz;
    double az = tz + rt[6] * rx + rt[7] * ry + rt[8] * rz;
    double dx = ax - tx, dy = ay - ty, dz = az - tz;
    double vax = vtx + wty * dz - wtz * dy;
    double vay = vty + wtz * dx - wtx * dz;
    double vaz = vtz + wtx * dy - wty * dx;
    double px = pos[0] * inv, py = pos[1] * inv, pz = pos[2] * inv;
    double k = prm[8], cd = prm[9];
    double fx = -k * (px - ax) - cd * (lin[0] * inv - vax);
    double fy = -k * (py - ay) - cd * (lin[1] * inv - vay);
    double fz = -k * (pz - az) - cd * (lin[2] * inv - vaz);
    double qref[4], conj[4], qe[4];
    quat_mul(lq, prm + 4, qref);
    conj[0] = -qref[0]; conj[1] = -qref[1]; conj[2] = -qref[2]; conj[3] = qref[3];
    quat_mul(qp, conj, qe);
    /* _rotvec_of_quat */
    double x = qe[0], y = qe[1], z = qe[2], w = qe[3], ex, ey, ez;
    if (w < 0.0) { x = -x; y = -y; z = -z; w = -w; }
    double s = sqrt(x * x + y * y + z * z);
    if (s < 1e-12) {
        ex = 2.0 * x; ey = 2.0 * y; ez = 2.0 * z;
    } else {
        double kk = 2.0 * atan2(s, w) / s;
        ex = kk * x; ey = kk * y; ez = kk * z;
    }
    double rp[9];
    quat_to_rot(qp, rp);
    double ox = ang[0] - wtx, oy = ang[1] - wty, oz = ang[2] - wtz;
    double el0 = rp[0] * ex + rp[3] * ey + rp[6] * ez;
    double el1 = rp[1] * ex + rp[4] * ey + rp[7] * ez;
    double el2 = rp[2] * ex + rp[5] * ey + rp[8] * ez;
    double wl0 = rp[0] * ox + rp[3] * oy + rp[6] * oz;
    double wl1 = rp[1] * ox + rp[4] * oy + rp[7] * oz;
    double wl2 = rp[2] * ox + rp[5] * oy + rp[8] * oz;
    double m0 = -prm[10] * el0 - prm[13] * wl0;
    double m1 = -prm[11] * el1 - prm[14] * wl1;
    double m2 = -prm[12] * el2 - prm[15] * wl2;
    double mx = rp[0] * m0 + rp[1] * m1 + rp[2] * m2;
    double my = rp[3] * m0 + rp[4] * m1 + rp[5] * m2;
    double mz = rp[6] * m0 + rp[7] * m1 + rp[8] * m2;
    double fl = prm[16], tl = prm[17];
    Py_buffer wb, pb;
    if (get_out(args[9], &wb, 6, "wrench") < 0) return NULL;
    if (get_out(args[10], &pb, 3, "point") < 0) { PyBuffer_Release(&wb); return NULL; }
    double *wo = (double *)wb.buf, *po = (double *)pb.buf;
    wo[0] = fx; wo[1] = fy; wo[2] = fz; wo[3] = mx; wo[4] = my; wo[5] = mz;
    po[0] = px; po[1] = py; po[2] = pz;
    PyBuffer_Release(&wb); PyBuffer_Release(&pb);
    double fs[3] = {fx * fl, fy * fl, fz * fl}, ts[3] = {mx * tl, my * tl, mz * tl};
    PyObject *f = tuple_of(fs, 3), *t = f ? tuple_of(ts, 3) : NULL;
    if (t == NULL) { Py_XDECREF(f); return NULL; }
    PyObject *res = PyTuple_Pack(2, f, t);
    Py_DECREF(f);
    Py_DECREF(t);
    return res;
}

/* ------------------------------------------------------------------------ contact sum */
/* contact_sum(points, px, py, pz) -> (fx, fy, fz, tx, ty, tz, min_distance), simulator units.
 * points: getContactPoints' tuple. Reference: stiffrl.sim.contact.contact_wrench's loop. */
static int get3(PyObject *t, double *o) {
    if (!PyTuple_Check(t) || PyTuple_GET_SIZE(t) != 3) {
        PyErr_SetString(PyExc_ValueError, "contact point: expected a 3-tuple");
        return -1;
    }
    for (int i = 0; i < 3; i++) o[i] = PyFloat_AsDouble(PyTuple_GET_ITEM(t, i));
    return PyErr_Occurred() ? -1 : 0;
}

static PyObject *k_contact_sum(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    CHECK_NARGS("contact_sum", 4);
    PyObject *points = args[0];
    if (!PyTuple_Check(points)) {
        PyErr_SetString(PyExc_TypeError, "points: expected a tuple");
        return NULL;
    }
    double px = PyFloat_AsDouble(args[1]), py = PyFloat_AsDouble(args[2]), pz = PyFloat_AsDouble(args[3]);
    if (PyErr_Occurred()) return NULL;
    double fx = 0.0, fy = 0.0, fz = 0.0, tx = 0.0, ty = 0.0, tz = 0.0, min_d = INFINITY;
    Py_ssize_t n = PyTuple_GET_SIZE(points);
    for (Py_ssize_t k = 0; k < n; k++) {
        PyObject *cp = PyTuple_GET_ITEM(points, k);
        if (!PyTuple_Check(cp) || PyTuple_GET_SIZE(cp) < 14) {
            PyErr_SetString(PyExc_ValueError, "contact point: expected a 14-tuple");
            return NULL;
        }
        double nrm[3], d1[3], d2[3], q[3];
        if (get3(PyTuple_GET_ITEM(cp, 7), nrm) < 0 || get3(PyTuple_GET_ITEM(cp, 11), d1) < 0 ||
            get3(PyTuple_GET_ITEM(cp, 13), d2) < 0 || get3(PyTuple_GET_ITEM(cp, 6), q) < 0)
            return NULL;
        double dist = PyFloat_AsDouble(PyTuple_GET_ITEM(cp, 8));
        double fn = PyFloat_AsDouble(PyTuple_GET_ITEM(cp, 9));
        double r1 = PyFloat_AsDouble(PyTuple_GET_ITEM(cp, 10));
        double r2 = PyFloat_AsDouble(PyTuple_GET_ITEM(cp, 12));
        if (PyErr_Occurred()) return NULL;
        double nx = nrm[0], ny = nrm[1], nz = nrm[2];
        double ax = d1[0], ay = d1[1], az = d1[2], bx = d2[0], by = d2[1], bz = d2[2];
        double handed = (ay * bz - az * by) * nx + (az * bx - ax * bz) * ny + (ax * by - ay * bx) * nz;
        double sign = handed >= 0.0 ? 1.0 : -1.0;
        double f1 = sign * r1, f2 = sign * r2;
        double cx = fn * nx + f1 * ax + f2 * bx;
        double cy = fn * ny + f1 * ay + f2 * by;
        double cz = fn * nz + f1 * az + f2 * bz;
        double rx = q[0] - px, ry = q[1] - py, rz = q[2] - pz;
        fx += cx; fy += cy; fz += cz;
        tx += ry * cz - rz * cy;
        ty += rz * cx - rx * cz;
        tz += rx * cy - ry * cx;
        /* Python's min(min_distance, d): returns min_distance unless d < min_distance */
        if (dist < min_d) min_d = dist;
    }
    double o[7] = {fx, fy, fz, tx, ty, tz, min_d};
    return tuple_of(o, 7);
}

/* ------------------------------------------------------------------------ wrist sensor */
/* sensor(tare, raw, bias, grasp_point, tip, out): the tared F/T reading at the tip (6) into out.
 * Reference: stiffrl.sim.sensor.WristSensor.read (before noise and low-pass). */
static PyObject *k_sensor(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    CHECK_NARGS("sensor", 6);
    double a[6], r[6], b[6], g[3], tp[3];
    if (read_doubles(args[0], a, 6, "tare") < 0 || read_doubles(args[1], r, 6, "raw") < 0 ||
        read_doubles(args[2], b, 6, "bias") < 0 || read_doubles(args[3], g, 3, "grasp_point") < 0 ||
        read_doubles(args[4], tp, 3, "tip") < 0)
        return NULL;
    Py_buffer ob;
    if (get_out(args[5], &ob, 6, "out") < 0) return NULL;
    double *w = (double *)ob.buf;
    double f0 = a[0] - r[0], f1 = a[1] - r[1], f2 = a[2] - r[2];
    double dx = g[0] - tp[0], dy = g[1] - tp[1], dz = g[2] - tp[2];
    w[0] = f0 + b[0];
    w[1] = f1 + b[1];
    w[2] = f2 + b[2];
    w[3] = (a[3] - r[3]) + dy * f2 - dz * f1 + b[3];
    w[4] = (a[4] - r[4]) + dz * f0 - dx * f2 + b[4];
    w[5] = (a[5] - r[5]) + dx * f1 - dy * f0 + b[5];
    PyBuffer_Release(&ob);
    Py_RETURN_NONE;
}

/* ------------------------------------------------------------------------ joint states */
/* joint_states(states, q_out, qd_out): getJointStates' (position, velocity, ...) per joint into two
 * float64 buffers. Reference: stiffrl.sim.robot.XArm6.read_joints. */
static PyObject *k_joint_states(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    CHECK_NARGS("joint_states", 3);
    PyObject *states = args[0];
    if (!PyTuple_Check(states) && !PyList_Check(states)) {
        PyErr_SetString(PyExc_TypeError, "states: expected a tuple or list");
        return NULL;
    }
    Py_ssize_t n = PySequence_Fast_GET_SIZE(states);
    Py_buffer qb, vb;
    if (get_out(args[1], &qb, n, "q_out") < 0) return NULL;
    if (get_out(args[2], &vb, n, "qd_out") < 0) { PyBuffer_Release(&qb); return NULL; }
    double *q = (double *)qb.buf, *qd = (double *)vb.buf;
    PyObject **items = PySequence_Fast_ITEMS(states);
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *st = items[i];
        if (!PyTuple_Check(st) || PyTuple_GET_SIZE(st) < 2) {
            PyErr_SetString(PyExc_ValueError, "states: each joint state is a tuple");
            break;
        }
        q[i] = PyFloat_AsDouble(PyTuple_GET_ITEM(st, 0));
        qd[i] = PyFloat_AsDouble(PyTuple_GET_ITEM(st, 1));
        if (PyErr_Occurred()) break;
    }
    PyBuffer_Release(&qb);
    PyBuffer_Release(&vb);
    if (PyErr_Occurred()) return NULL;
    Py_RETURN_NONE;
}

/* ------------------------------------------------------------------------ module */
static PyMethodDef methods[] = {
    {"kinematics", (PyCFunction)(void (*)(void))k_kinematics, METH_FASTCALL,
     "kinematics(first, links, q, out, want_jac): TCP pose (and Jacobian) into out."},
    {"pose_error", (PyCFunction)(void (*)(void))k_pose_error, METH_FASTCALL,
     "pose_error(p, d, pos, rot) -> (p - pos, rotvec(D R^T))."},
    {"rotvec_times", (PyCFunction)(void (*)(void))k_rotvec_times, METH_FASTCALL,
     "rotvec_times(wx, wy, wz, R) -> row-major rotvec_to_matrix(w) @ R."},
    {"pd_dob", (PyCFunction)(void (*)(void))k_pd_dob, METH_FASTCALL,
     "pd_dob(...): one step of the joint PD + disturbance observer."},
    {"grasp", (PyCFunction)(void (*)(void))k_grasp, METH_FASTCALL,
     "grasp(...): the compliant grasp's spring-damper wrench."},
    {"contact_sum", (PyCFunction)(void (*)(void))k_contact_sum, METH_FASTCALL,
     "contact_sum(points, px, py, pz) -> summed contact wrench and the smallest distance."},
    {"sensor", (PyCFunction)(void (*)(void))k_sensor, METH_FASTCALL,
     "sensor(tare, raw, bias, grasp_point, tip, out): the tared wrist F/T reading at the tip."},
    {"joint_states", (PyCFunction)(void (*)(void))k_joint_states, METH_FASTCALL,
     "joint_states(states, q_out, qd_out): getJointStates' positions and velocities into buffers."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_kernels",
                                    "The 1 kHz loop's float arithmetic, compiled (see the source).", -1,
                                    methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__kernels(void) { return PyModule_Create(&module); }

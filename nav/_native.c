/*
 * Ahead-of-time compiled kernels of the route planner (mapcal.nav._native).
 *
 * The same loops as the numba kernels in bucket_field.py (_dial), astar_field.py
 * (_astar) and costmap.py (_merge_inflation), step for step and in the same floating-point
 * order, so both give identical results (tests/nav/test_native.py). Built at
 * install time when a C compiler is present; without it the package falls
 * back to numba, whose import and first dispatch cost ~0.4 s per process.
 *
 * Arrays arrive through the buffer protocol (C-contiguous, checked here);
 * the loops run without the GIL.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define NO_INFORMATION 255
#define INSCRIBED_INFLATED_OBSTACLE 253

static int
need(Py_buffer *b, Py_ssize_t itemsize, Py_ssize_t count, const char *what)
{
    if (b->itemsize != itemsize || b->len != itemsize * count) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd items of %zd bytes, got %zd bytes",
                     what, count, itemsize, b->len);
        return 0;
    }
    return 1;
}

/* Bucket queue of flat cell indices: nb buckets of cap entries each, grown by doubling. */
typedef struct {
    int32_t *buf;
    int64_t *count;
    int64_t nb, cap;
} buckets;

static int
grow(buckets *q)
{
    int64_t cap2 = 2 * q->cap;
    int32_t *bigger = (int32_t *)malloc((size_t)(q->nb * cap2) * sizeof(int32_t));
    if (bigger == NULL)
        return 0;
    for (int64_t b = 0; b < q->nb; b++)
        memcpy(bigger + b * cap2, q->buf + b * q->cap, (size_t)q->count[b] * sizeof(int32_t));
    free(q->buf);
    q->buf = bigger;
    q->cap = cap2;
    return 1;
}

/* Dial's algorithm from the goal; see bucket_field._dial for the invariants. Returns 0 on
 * memory exhaustion. */
static int
dial(const uint8_t *c, const double *lut, int64_t wp, double *dist, uint8_t *done,
     buckets *q, int64_t goal, int64_t stop, double delta)
{
    const double sq2h = 0.5 * sqrt(2.0);
    const double inv = 1.0 / delta;
    const int64_t offs[8] = {1, -1, wp, -wp, wp + 1, wp - 1, -wp + 1, -wp - 1};
    const int64_t side_a[8] = {0, 0, 0, 0, wp, wp, -wp, -wp};
    const int64_t side_b[8] = {0, 0, 0, 0, 1, -1, 1, -1};
    const double wgt[8] = {0.5, 0.5, 0.5, 0.5, sq2h, sq2h, sq2h, sq2h};
    int64_t k = 0, pending = 1;
    dist[goal] = 0.0;
    q->buf[0] = (int32_t)goal;
    q->count[0] = 1;
    while (pending > 0) {
        int64_t slot = k % q->nb;
        int64_t m = q->count[slot];
        for (int64_t i = 0; i < m; i++) {
            int64_t u = q->buf[slot * q->cap + i];
            if (done[u])
                continue;
            done[u] = 1;
            double du = dist[u];
            double tu = lut[c[u]];
            for (int j = 0; j < 8; j++) {
                int64_t v = u + offs[j];
                double tv = lut[c[v]];
                if (isinf(tv))
                    continue;
                if (j >= 4 && (isinf(lut[c[u + side_a[j]]]) || isinf(lut[c[u + side_b[j]]])))
                    continue; /* no corner cutting */
                double nd = du + wgt[j] * (tu + tv);
                double old = dist[v];
                if (nd < old) {
                    dist[v] = nd;
                    int64_t kb = (int64_t)(nd * inv);
                    if (kb <= k)
                        kb = k + 1;
                    if (!isinf(old) && (int64_t)(old * inv) == kb)
                        continue; /* already queued in that bucket */
                    int64_t s2 = kb % q->nb;
                    if (q->count[s2] == q->cap && !grow(q))
                        return 0;
                    q->buf[s2 * q->cap + q->count[s2]] = (int32_t)v;
                    q->count[s2] += 1;
                    pending += 1;
                }
            }
        }
        pending -= m;
        q->count[slot] = 0;
        if (stop >= 0 && done[stop])
            break; /* every label up to the stop cell's bucket is exact */
        k += 1;
    }
    return 1;
}

/* Whether every cell of the grid's outer ring is impassable (an infinite cost): the kernels
 * step to the 8 neighbours of every passable cell they reach without a bounds check, so the
 * ring (pad_costs) is what keeps them inside the buffers. O(perimeter). */
static int
ring_impassable(const uint8_t *c, const double *lut, Py_ssize_t n, Py_ssize_t wp)
{
    Py_ssize_t rows = n / wp;
    if (wp < 3 || rows < 3)
        return 0;
    for (Py_ssize_t j = 0; j < wp; j++)
        if (!isinf(lut[c[j]]) || !isinf(lut[c[n - wp + j]]))
            return 0;
    for (Py_ssize_t r = 1; r < rows - 1; r++)
        if (!isinf(lut[c[r * wp]]) || !isinf(lut[c[r * wp + wp - 1]]))
            return 0;
    return 1;
}

/* The cell is inside the ring (not on the outer rows or columns). */
static int
interior(Py_ssize_t cell, Py_ssize_t n, Py_ssize_t wp)
{
    return cell >= wp && cell < n - wp && cell % wp != 0 && cell % wp != wp - 1;
}

static PyObject *
py_dial(PyObject *self, PyObject *args)
{
    Py_buffer c, lut, dist, done;
    Py_ssize_t wp, goal, stop, nb, cap;
    double delta;
    (void)self;
    if (!PyArg_ParseTuple(args, "y*y*nw*w*nndnn", &c, &lut, &wp, &dist, &done, &goal, &stop,
                          &delta, &nb, &cap))
        return NULL;
    PyObject *result = NULL;
    Py_ssize_t n = c.len;
    if (!need(&c, 1, n, "costs") || !need(&lut, 8, 256, "lut") || !need(&dist, 8, n, "dist")
        || !need(&done, 1, n, "done"))
        goto out;
    if (n >= INT32_MAX || wp < 3 || n % wp != 0 || !interior(goal, n, wp) || stop >= n
        || (stop >= 0 && !interior(stop, n, wp)) || nb < 1 || cap < 1 || !(delta > 0.0)) {
        PyErr_SetString(PyExc_ValueError, "dial: bad sizes or arguments");
        goto out;
    }
    if (!ring_impassable((const uint8_t *)c.buf, (const double *)lut.buf, n, wp)) {
        PyErr_SetString(PyExc_ValueError, "dial: the grid's outer ring must be impassable");
        goto out;
    }
    buckets q;
    q.nb = nb;
    q.cap = cap;
    q.buf = (int32_t *)malloc((size_t)(nb * cap) * sizeof(int32_t));
    q.count = (int64_t *)calloc((size_t)nb, sizeof(int64_t));
    if (q.buf == NULL || q.count == NULL) {
        free(q.buf);
        free(q.count);
        PyErr_NoMemory();
        goto out;
    }
    int ok;
    Py_BEGIN_ALLOW_THREADS
    ok = dial((const uint8_t *)c.buf, (const double *)lut.buf, wp, (double *)dist.buf,
              (uint8_t *)done.buf, &q, goal, stop, delta);
    Py_END_ALLOW_THREADS
    free(q.buf);
    free(q.count);
    if (!ok) {
        PyErr_NoMemory();
        goto out;
    }
    result = Py_None;
    Py_INCREF(result);
out:
    PyBuffer_Release(&c);
    PyBuffer_Release(&lut);
    PyBuffer_Release(&dist);
    PyBuffer_Release(&done);
    return result;
}

/* Binary heap of A*'s open set: (f, h, cell), ordered by f, ties towards the smaller h. */
typedef struct {
    double *f, *h;
    int64_t *node;
    int64_t n, cap;
} heap;

static int
heap_grow(heap *q)
{
    int64_t cap2 = 2 * q->cap;
    double *f = (double *)realloc(q->f, (size_t)cap2 * sizeof(double));
    if (f == NULL)
        return 0;
    q->f = f;
    double *h = (double *)realloc(q->h, (size_t)cap2 * sizeof(double));
    if (h == NULL)
        return 0;
    q->h = h;
    int64_t *node = (int64_t *)realloc(q->node, (size_t)cap2 * sizeof(int64_t));
    if (node == NULL)
        return 0;
    q->node = node;
    q->cap = cap2;
    return 1;
}

/* A* from source until target is closed; see astar_field._astar (the same steps). Returns
 * the number of cells closed, or -1 on memory exhaustion. */
static int64_t
astar(const uint8_t *c, const double *lut, int64_t wp, double *dist, uint8_t *done, heap *q,
      int64_t source, int64_t target, double hmin)
{
    const double sq2h = 0.5 * sqrt(2.0);
    const int64_t offs[8] = {1, -1, wp, -wp, wp + 1, wp - 1, -wp + 1, -wp - 1};
    const int64_t side_a[8] = {0, 0, 0, 0, wp, wp, -wp, -wp};
    const int64_t side_b[8] = {0, 0, 0, 0, 1, -1, 1, -1};
    const double wgt[8] = {0.5, 0.5, 0.5, 0.5, sq2h, sq2h, sq2h, sq2h};
    const int64_t tr = target / wp, tc = target % wp;
    double *hf = q->f, *hh = q->h;
    int64_t *hn = q->node;
    double dr = (double)(source / wp - tr), dc = (double)(source % wp - tc);
    double h0 = hmin * sqrt(dr * dr + dc * dc);
    int64_t n = 1, closed = 0;
    dist[source] = 0.0;
    hf[0] = h0;
    hh[0] = h0;
    hn[0] = source;
    while (n > 0) {
        int64_t u = hn[0];
        n -= 1;
        if (n > 0) { /* the last entry to the root, sifted down */
            double f = hf[n], h = hh[n];
            int64_t x = hn[n], i = 0;
            for (;;) {
                int64_t k = 2 * i + 1;
                if (k >= n)
                    break;
                if (k + 1 < n && (hf[k + 1] < hf[k] || (hf[k + 1] == hf[k] && hh[k + 1] < hh[k])))
                    k += 1;
                if (hf[k] < f || (hf[k] == f && hh[k] < h)) {
                    hf[i] = hf[k];
                    hh[i] = hh[k];
                    hn[i] = hn[k];
                    i = k;
                } else {
                    break;
                }
            }
            hf[i] = f;
            hh[i] = h;
            hn[i] = x;
        }
        if (done[u])
            continue; /* a stale entry */
        done[u] = 1;
        closed += 1;
        if (u == target)
            break;
        double du = dist[u];
        double tu = lut[c[u]];
        for (int j = 0; j < 8; j++) {
            int64_t v = u + offs[j];
            if (done[v])
                continue; /* closed: exact (consistent h) */
            double tv = lut[c[v]];
            if (isinf(tv))
                continue;
            if (j >= 4 && (isinf(lut[c[u + side_a[j]]]) || isinf(lut[c[u + side_b[j]]])))
                continue; /* no corner cutting */
            double nd = du + wgt[j] * (tu + tv);
            if (nd < dist[v]) {
                dist[v] = nd;
                double ddr = (double)(v / wp - tr), ddc = (double)(v % wp - tc);
                double h = hmin * sqrt(ddr * ddr + ddc * ddc);
                double f = nd + h;
                if (n == q->cap) {
                    if (!heap_grow(q))
                        return -1;
                    hf = q->f;
                    hh = q->h;
                    hn = q->node;
                }
                int64_t i = n; /* sift up */
                n += 1;
                while (i > 0) {
                    int64_t p = (i - 1) / 2;
                    if (f < hf[p] || (f == hf[p] && h < hh[p])) {
                        hf[i] = hf[p];
                        hh[i] = hh[p];
                        hn[i] = hn[p];
                        i = p;
                    } else {
                        break;
                    }
                }
                hf[i] = f;
                hh[i] = h;
                hn[i] = v;
            }
        }
    }
    return closed;
}

static PyObject *
py_astar(PyObject *self, PyObject *args)
{
    Py_buffer c, lut, dist, done;
    Py_ssize_t wp, source, target, cap;
    double hmin;
    (void)self;
    if (!PyArg_ParseTuple(args, "y*y*nw*w*nndn", &c, &lut, &wp, &dist, &done, &source, &target,
                          &hmin, &cap))
        return NULL;
    PyObject *result = NULL;
    Py_ssize_t n = c.len;
    if (!need(&c, 1, n, "costs") || !need(&lut, 8, 256, "lut") || !need(&dist, 8, n, "dist")
        || !need(&done, 1, n, "done"))
        goto out;
    if (wp < 3 || n % wp != 0 || !interior(source, n, wp) || !interior(target, n, wp) || cap < 1
        || !(hmin > 0.0)) {
        PyErr_SetString(PyExc_ValueError, "astar: bad sizes or arguments");
        goto out;
    }
    if (!ring_impassable((const uint8_t *)c.buf, (const double *)lut.buf, n, wp)) {
        PyErr_SetString(PyExc_ValueError, "astar: the grid's outer ring must be impassable");
        goto out;
    }
    heap q;
    q.n = 0;
    q.cap = cap;
    q.f = (double *)malloc((size_t)cap * sizeof(double));
    q.h = (double *)malloc((size_t)cap * sizeof(double));
    q.node = (int64_t *)malloc((size_t)cap * sizeof(int64_t));
    int64_t closed = -1;
    if (q.f != NULL && q.h != NULL && q.node != NULL) {
        Py_BEGIN_ALLOW_THREADS
        closed = astar((const uint8_t *)c.buf, (const double *)lut.buf, wp, (double *)dist.buf,
                       (uint8_t *)done.buf, &q, source, target, hmin);
        Py_END_ALLOW_THREADS
    }
    free(q.f);
    free(q.h);
    free(q.node);
    if (closed < 0) {
        PyErr_NoMemory();
        goto out;
    }
    result = PyLong_FromLongLong((long long)closed);
out:
    PyBuffer_Release(&c);
    PyBuffer_Release(&lut);
    PyBuffer_Release(&dist);
    PyBuffer_Release(&done);
    return result;
}

static PyObject *
py_merge_inflation(PyObject *self, PyObject *args)
{
    Py_buffer st, dt, lut, merged, distance;
    int inflate_unknown;
    (void)self;
    if (!PyArg_ParseTuple(args, "y*y*y*pw*w*", &st, &dt, &lut, &inflate_unknown, &merged,
                          &distance))
        return NULL;
    PyObject *result = NULL;
    Py_ssize_t n = st.len;
    if (!need(&st, 1, n, "static") || !need(&dt, 4, n, "dt") || lut.itemsize != 1 || lut.len < 1
        || !need(&merged, 1, n, "merged") || !need(&distance, 4, n, "distance")) {
        if (!PyErr_Occurred())
            PyErr_SetString(PyExc_ValueError, "merge_inflation: lut must be uint8");
        goto out;
    }
    const uint8_t *s = (const uint8_t *)st.buf, *table = (const uint8_t *)lut.buf;
    const float *d = (const float *)dt.buf;
    uint8_t *out = (uint8_t *)merged.buf;
    float *dd = (float *)distance.buf;
    int64_t last = (int64_t)lut.len - 1;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < n; i++) {
        double di = (double)d[i];
        int64_t d2 = (int64_t)nearbyint(di * di); /* round half to even, as np.rint */
        uint8_t cost = table[d2 < last ? d2 : last];
        if (s[i] == NO_INFORMATION) {
            int keep = inflate_unknown ? cost == 0 : cost < INSCRIBED_INFLATED_OBSTACLE;
            out[i] = keep ? NO_INFORMATION : cost;
        } else {
            out[i] = s[i] > cost ? s[i] : cost;
        }
        dd[i] = (float)sqrt((double)(float)d2);
    }
    Py_END_ALLOW_THREADS
    result = Py_None;
    Py_INCREF(result);
out:
    PyBuffer_Release(&st);
    PyBuffer_Release(&dt);
    PyBuffer_Release(&lut);
    PyBuffer_Release(&merged);
    PyBuffer_Release(&distance);
    return result;
}

/* Steepest descent on the flat padded potential (bucket_field._descend's steps). Returns a
 * malloc'd array of visited flat indices (a final -1 on a stall) and its length in *len. */
static int64_t *
descend(const double *p, const uint8_t *c, const double *lut, int64_t wp, int64_t start,
        Py_ssize_t *len)
{
    const double sq2 = sqrt(2.0);
    const int64_t offs[8] = {1, wp, -1, -wp, wp + 1, wp - 1, -wp + 1, -wp - 1};
    const int64_t side_a[8] = {0, 0, 0, 0, wp, wp, -wp, -wp};
    const int64_t side_b[8] = {0, 0, 0, 0, 1, -1, 1, -1};
    Py_ssize_t cap = 1024, m = 1;
    int64_t *out = (int64_t *)malloc((size_t)cap * sizeof(int64_t));
    if (out == NULL)
        return NULL;
    int64_t cur = start;
    out[0] = start;
    while (p[cur] != 0.0) {
        int64_t best = -1;
        double best_val = INFINITY;
        double tc = lut[c[cur]];
        for (int j = 0; j < 8; j++) {
            int64_t v = cur + offs[j];
            double tv = lut[c[v]], val;
            if (isinf(tv))
                continue;
            if (j >= 4) {
                if (isinf(lut[c[cur + side_a[j]]]) || isinf(lut[c[cur + side_b[j]]]))
                    continue;
                val = p[v] + sq2 * 0.5 * (tc + tv);
            } else {
                val = p[v] + 0.5 * (tc + tv);
            }
            if (val < best_val) {
                best = v;
                best_val = val;
            }
        }
        if (m == cap) {
            int64_t *bigger = (int64_t *)realloc(out, (size_t)(2 * cap) * sizeof(int64_t));
            if (bigger == NULL) {
                free(out);
                return NULL;
            }
            out = bigger;
            cap *= 2;
        }
        if (best < 0 || p[best] >= p[cur]) {
            out[m++] = -1;
            break;
        }
        cur = best;
        out[m++] = cur;
    }
    *len = m;
    return out;
}

static PyObject *
py_descend(PyObject *self, PyObject *args)
{
    Py_buffer pot, c, lut;
    Py_ssize_t wp, start;
    (void)self;
    if (!PyArg_ParseTuple(args, "y*y*y*nn", &pot, &c, &lut, &wp, &start))
        return NULL;
    PyObject *result = NULL;
    Py_ssize_t n = c.len, len = 0;
    if (!need(&c, 1, n, "costs") || !need(&pot, 8, n, "pot") || !need(&lut, 8, 256, "lut"))
        goto out;
    if (wp < 3 || n % wp != 0 || !interior(start, n, wp)) {
        PyErr_SetString(PyExc_ValueError, "descend: bad sizes or start cell");
        goto out;
    }
    if (!ring_impassable((const uint8_t *)c.buf, (const double *)lut.buf, n, wp)) {
        PyErr_SetString(PyExc_ValueError, "descend: the grid's outer ring must be impassable");
        goto out;
    }
    int64_t *cells;
    Py_BEGIN_ALLOW_THREADS
    cells = descend((const double *)pot.buf, (const uint8_t *)c.buf, (const double *)lut.buf, wp,
                    start, &len);
    Py_END_ALLOW_THREADS
    if (cells == NULL) {
        PyErr_NoMemory();
        goto out;
    }
    result = PyBytes_FromStringAndSize((const char *)cells, len * (Py_ssize_t)sizeof(int64_t));
    free(cells);
out:
    PyBuffer_Release(&pot);
    PyBuffer_Release(&c);
    PyBuffer_Release(&lut);
    return result;
}

static PyMethodDef methods[] = {
    {"astar", py_astar, METH_VARARGS,
     "astar(costs, lut, wp, dist, done, source, target, hmin, capacity) -> cells closed: exact A* "
     "from flat cell source until target is closed, filling dist and done in place."},
    {"descend", py_descend, METH_VARARGS,
     "descend(pot, costs, lut, wp, start) -> bytes of int64 flat indices from start down the padded "
     "potential to the goal (a final -1 when the descent stalls)."},
    {"dial", py_dial, METH_VARARGS,
     "dial(costs, lut, wp, dist, done, goal, stop, delta, nbuckets, capacity): exact bucket-queue "
     "Dijkstra from flat cell goal on the padded costmap, filling dist and done in place."},
    {"merge_inflation", py_merge_inflation, METH_VARARGS,
     "merge_inflation(static, dt, lut, inflate_unknown, merged, distance): one pass per cell, "
     "squared distance -> cost, merged with the static layer's rules, in place."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_native",
    "Ahead-of-time compiled route-planner kernels (the numba kernels' twins).", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC
PyInit__native(void)
{
    return PyModule_Create(&module);
}

/* A call path below numba's dispatcher for the compiled evaluator's small calls.

   finite_screw/evaluators/numba/callbacks.py compiles its FK and Jacobian kernels also
   as C callbacks (numba.cfunc: a C function pointer, public numba API) of one
   signature,

       long long kernel(const double *q, long long B, const double *m, double *out);

   (q: B configurations, C order; m: a packed model array; out: the result of
   the B configurations, C order; returns 0, or a non-zero status for bad
   input). A Kernel binds one such pointer to one packed model array and one
   result shape; calling it with q does, in C, what the Python lean path did
   around numba's dispatcher (type checks, np.empty, the call): for one
   configuration that overhead was larger than the kinematics.

   Kernel(q) returns a new float64 array of shape out_shape (q of shape
   (n_in,)) or (B,) + out_shape (q of shape (B, n_in), 1 <= B <= max_batch),
   or None when q is anything else (another type, dtype, byte order, layout or
   shape) or the kernel reported bad input: the caller then takes its general
   path, which converts, checks and raises the typed error. No kinematics is
   written here. The GIL is released from release_from configurations up, as
   the batch kernels do. A Kernel is immutable, so threads may share it.

   NumbaEvaluator.forward_kinematics and .jacobian (evaluators/numba/
   evaluator.py) call the Kernel of their frame (and reference) first. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stddef.h>
#include <stdint.h>
#include <numpy/arrayobject.h>

typedef long long (*kernel_fn)(const double *q, long long B, const double *m, double *out);

typedef struct {
    PyObject_HEAD
    vectorcallfunc vectorcall;
    kernel_fn fn;
    PyObject *m;             /* the packed model array: kept alive, never written */
    const double *m_data;
    npy_intp n_in;           /* q's last axis */
    int out_ndim;            /* of one configuration's result */
    npy_intp out_dims[NPY_MAXDIMS];
    npy_intp max_batch;
    npy_intp release_from;   /* release the GIL from this batch up */
} Kernel;

/* The result for q, or None (a new reference either way; NULL on an error). */
static PyObject *
run_kernel(Kernel *self, PyObject *q_)
{
    if (!PyArray_CheckExact(q_)) Py_RETURN_NONE;
    PyArrayObject *q = (PyArrayObject *)q_;
    if (PyArray_TYPE(q) != NPY_DOUBLE || !PyArray_ISNOTSWAPPED(q) || !PyArray_ISCARRAY_RO(q)) Py_RETURN_NONE;
    int nd = PyArray_NDIM(q);
    npy_intp *qd = PyArray_DIMS(q);
    npy_intp dims[NPY_MAXDIMS + 1];
    npy_intp B;
    int k = 0;
    if (nd == 1 && qd[0] == self->n_in) {
        B = 1;
    } else if (nd == 2 && qd[1] == self->n_in && qd[0] > 0 && qd[0] <= self->max_batch) {
        B = qd[0];
        dims[k++] = B;
    } else {
        Py_RETURN_NONE;
    }
    for (int i = 0; i < self->out_ndim; i++) dims[k++] = self->out_dims[i];
    PyArrayObject *out = (PyArrayObject *)PyArray_EMPTY(k, dims, NPY_DOUBLE, 0);
    if (out == NULL) return NULL;
    long long status;
    if (B >= self->release_from) {
        Py_BEGIN_ALLOW_THREADS
        status = self->fn((const double *)PyArray_DATA(q), B, self->m_data, (double *)PyArray_DATA(out));
        Py_END_ALLOW_THREADS
    } else {
        status = self->fn((const double *)PyArray_DATA(q), B, self->m_data, (double *)PyArray_DATA(out));
    }
    if (status != 0) {
        Py_DECREF(out);
        Py_RETURN_NONE;
    }
    return (PyObject *)out;
}

static PyObject *
Kernel_vectorcall(PyObject *self, PyObject *const *args, size_t nargsf, PyObject *kwnames)
{
    if (PyVectorcall_NARGS(nargsf) != 1 || kwnames != NULL) {
        PyErr_SetString(PyExc_TypeError, "expected one positional argument, q");
        return NULL;
    }
    return run_kernel((Kernel *)self, args[0]);
}

static PyObject *
Kernel_new(PyTypeObject *type, PyObject *args, PyObject *kw)
{
    static char *names[] = {"address", "m", "n_in", "out_shape", "max_batch", "release_from", NULL};
    unsigned long long address;
    PyObject *m, *shape;
    Py_ssize_t n_in, max_batch, release_from;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "KO!nOnn", names, &address, &PyArray_Type, &m, &n_in,
                                     &shape, &max_batch, &release_from))
        return NULL;
    if (PyArray_TYPE((PyArrayObject *)m) != NPY_DOUBLE || !PyArray_ISCARRAY_RO((PyArrayObject *)m)
        || !PyArray_ISNOTSWAPPED((PyArrayObject *)m)) {
        PyErr_SetString(PyExc_ValueError, "m: expected a C-contiguous native float64 array");
        return NULL;
    }
    if (address == 0 || n_in < 0 || max_batch < 1 || release_from < 1) {
        PyErr_SetString(PyExc_ValueError, "address, max_batch, release_from: expected positive values; n_in: non-negative");
        return NULL;
    }
    PyObject *seq = PySequence_Fast(shape, "out_shape: expected a sequence of ints");
    if (seq == NULL) return NULL;
    Py_ssize_t n = PySequence_Fast_GET_SIZE(seq);
    if (n > NPY_MAXDIMS - 1) { Py_DECREF(seq); PyErr_SetString(PyExc_ValueError, "out_shape: too many axes"); return NULL; }
    Kernel *self = (Kernel *)type->tp_alloc(type, 0);
    if (self == NULL) { Py_DECREF(seq); return NULL; }
    for (Py_ssize_t i = 0; i < n; i++) {
        self->out_dims[i] = PyLong_AsSsize_t(PySequence_Fast_GET_ITEM(seq, i));
        if (self->out_dims[i] < 0 && !PyErr_Occurred())
            PyErr_SetString(PyExc_ValueError, "out_shape: expected non-negative ints");
    }
    Py_DECREF(seq);
    if (PyErr_Occurred()) { Py_DECREF(self); return NULL; }
    self->vectorcall = Kernel_vectorcall;
    self->fn = (kernel_fn)(uintptr_t)address;
    Py_INCREF(m);
    self->m = m;
    self->m_data = (const double *)PyArray_DATA((PyArrayObject *)m);
    self->n_in = n_in;
    self->out_ndim = (int)n;
    self->max_batch = max_batch;
    self->release_from = release_from;
    return (PyObject *)self;
}

static void
Kernel_dealloc(Kernel *self)
{
    Py_XDECREF(self->m);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static PyTypeObject KernelType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "finite_screw.evaluators.numba._fastcall.Kernel",
    .tp_basicsize = sizeof(Kernel),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_VECTORCALL,
    .tp_vectorcall_offset = offsetof(Kernel, vectorcall),
    .tp_call = PyVectorcall_Call,
    .tp_new = Kernel_new,
    .tp_dealloc = (destructor)Kernel_dealloc,
    .tp_doc = "Kernel(address, m, n_in, out_shape, max_batch, release_from)",
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_fastcall",
    "A call path below numba's dispatcher (see the comment atop _fastcall.c).", -1, NULL};

PyMODINIT_FUNC
PyInit__fastcall(void)
{
    import_array();
    if (PyType_Ready(&KernelType) < 0) return NULL;
    PyObject *mod = PyModule_Create(&module);
    if (mod == NULL) return NULL;
    Py_INCREF(&KernelType);
    if (PyModule_AddObject(mod, "Kernel", (PyObject *)&KernelType) < 0) { Py_DECREF(&KernelType); Py_DECREF(mod); return NULL; }
    return mod;
}

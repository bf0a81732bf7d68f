/* A call path below numba's dispatcher for the compiled evaluator's small calls.

   finite_screw/evaluators/numba.py compiles its FK and Jacobian kernels also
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

   Lean (below) is the evaluator's forward_kinematics / jacobian itself: it
   picks the Kernel of the call's frame (and reference) from a dict and runs
   it, or passes the call on unchanged to the Python method that does
   everything else. Without it, the Python layer around the Kernel cost as
   much as the Kernel (the core bench's "C call path" row). */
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
    .tp_name = "finite_screw.evaluators._fastcall.Kernel",
    .tp_basicsize = sizeof(Kernel),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_VECTORCALL,
    .tp_vectorcall_offset = offsetof(Kernel, vectorcall),
    .tp_call = PyVectorcall_Call,
    .tp_new = Kernel_new,
    .tp_dealloc = (destructor)Kernel_dealloc,
    .tp_doc = "Kernel(address, m, n_in, out_shape, max_batch, release_from)",
};

/* ------------------------------------------------------------------ Lean

   Lean(kernels, general, names, n_key, n_positional, defaults): a callable
   with the signature general(q, *names) (the first n_positional names may
   be passed by position, all by keyword) whose first n_key parameters after
   q pick a Kernel from the dict kernels (the value itself as the key if
   n_key is 1, else the tuple of the values). A call whose other parameters
   are all their defaults (the default object itself, or an equal str:
   out=None, backend="auto"), whose key is in kernels and whose
   Kernel returns a result, returns it; every other call (another key, out=,
   an unhashable key, bad input, a wrong call) is passed on to general as it
   came, which does all the checking. defaults: one per name (the first
   len(names) - len(defaults) names have none, and are key names). kernels
   may be filled later (under the GIL). */

#define MAX_NAMES 8

typedef struct {
    PyObject_HEAD
    vectorcallfunc vectorcall;
    PyObject *kernels;
    PyObject *general;
    PyObject *names;      /* a tuple of str */
    PyObject *defaults;   /* a tuple, for the last names */
    Py_ssize_t n_key, n_positional;
} Lean;

static PyObject *
Lean_vectorcall(PyObject *self_, PyObject *const *args, size_t nargsf, PyObject *kwnames)
{
    Lean *self = (Lean *)self_;
    Py_ssize_t nargs = PyVectorcall_NARGS(nargsf);
    Py_ssize_t n = PyTuple_GET_SIZE(self->names), n_required = n - PyTuple_GET_SIZE(self->defaults);
    PyObject *values[MAX_NAMES] = {NULL};
    if (nargs < 1 || nargs - 1 > self->n_positional) goto general;
    for (Py_ssize_t i = 0; i < nargs - 1; i++) values[i] = args[1 + i];
    if (kwnames != NULL) {
        for (Py_ssize_t k = 0; k < PyTuple_GET_SIZE(kwnames); k++) {
            PyObject *name = PyTuple_GET_ITEM(kwnames, k);
            Py_ssize_t i = 0;
            for (; i < n; i++) {
                PyObject *want = PyTuple_GET_ITEM(self->names, i);
                if (name == want || PyUnicode_Compare(name, want) == 0) break;
            }
            if (i == n || values[i] != NULL) goto general;  /* unknown, or given twice */
            values[i] = args[nargs + k];
        }
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        if (values[i] == NULL) {
            if (i < n_required) goto general;
            values[i] = PyTuple_GET_ITEM(self->defaults, i - n_required);
        }
    }
    for (Py_ssize_t i = self->n_key; i < n; i++) {  /* out=None, backend="auto", ... */
        PyObject *d = PyTuple_GET_ITEM(self->defaults, i - n_required);
        /* Identity, or equal str (backend="auto"): never a comparison by value,
           which for an array (out=) is elementwise over the whole array. */
        if (values[i] != d && !(PyUnicode_CheckExact(values[i]) && PyUnicode_CheckExact(d)
                                && PyUnicode_Compare(values[i], d) == 0))
            goto general;
    }
    PyObject *kernel;
    if (self->n_key == 1) {
        kernel = PyDict_GetItemWithError(self->kernels, values[0]);  /* borrowed */
    } else {
        PyObject *key = PyTuple_New(self->n_key);
        if (key == NULL) return NULL;
        for (Py_ssize_t i = 0; i < self->n_key; i++) {
            Py_INCREF(values[i]);
            PyTuple_SET_ITEM(key, i, values[i]);
        }
        kernel = PyDict_GetItemWithError(self->kernels, key);
        Py_DECREF(key);
    }
    if (kernel == NULL) {
        PyErr_Clear();  /* not there, or unhashable: general says which */
        goto general;
    }
    if (!PyObject_TypeCheck(kernel, &KernelType)) goto general;
    Py_INCREF(kernel);  /* the dict may change while the kernel runs without the GIL */
    PyObject *result = run_kernel((Kernel *)kernel, args[0]);
    Py_DECREF(kernel);
    if (result != Py_None) return result;  /* an array, or NULL: an error */
    Py_DECREF(result);
general:
    return PyObject_Vectorcall(self->general, args, nargsf, kwnames);
}

static PyObject *
Lean_new(PyTypeObject *type, PyObject *args, PyObject *kw)
{
    static char *names_[] = {"kernels", "general", "names", "n_key", "n_positional", "defaults", NULL};
    PyObject *kernels, *general, *names, *defaults;
    Py_ssize_t n_key, n_positional;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "O!OO!nnO!", names_, &PyDict_Type, &kernels, &general,
                                     &PyTuple_Type, &names, &n_key, &n_positional, &PyTuple_Type, &defaults))
        return NULL;
    Py_ssize_t n = PyTuple_GET_SIZE(names);
    if (!PyCallable_Check(general) || n < 1 || n > MAX_NAMES || n_key < 1 || n_key >= n
        || n_positional < 0 || n_positional > n || PyTuple_GET_SIZE(defaults) > n
        || PyTuple_GET_SIZE(defaults) < n - n_key) {
        PyErr_SetString(PyExc_ValueError, "Lean: expected a callable general, 1 <= n_key < len(names) <= 8, "
                                          "0 <= n_positional <= len(names), and a default for every non-key name");
        return NULL;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        if (!PyUnicode_Check(PyTuple_GET_ITEM(names, i))) {
            PyErr_SetString(PyExc_ValueError, "names: expected a tuple of str");
            return NULL;
        }
    }
    Lean *self = (Lean *)type->tp_alloc(type, 0);
    if (self == NULL) return NULL;
    self->vectorcall = Lean_vectorcall;
    Py_INCREF(kernels); self->kernels = kernels;
    Py_INCREF(general); self->general = general;
    Py_INCREF(names); self->names = names;
    Py_INCREF(defaults); self->defaults = defaults;
    self->n_key = n_key;
    self->n_positional = n_positional;
    return (PyObject *)self;
}

static int
Lean_traverse(Lean *self, visitproc visit, void *arg)
{
    Py_VISIT(self->kernels);
    Py_VISIT(self->general);
    return 0;
}

static int
Lean_clear(Lean *self)
{
    Py_CLEAR(self->kernels);
    Py_CLEAR(self->general);
    return 0;
}

static void
Lean_dealloc(Lean *self)
{
    PyObject_GC_UnTrack(self);
    Lean_clear(self);
    Py_XDECREF(self->names);
    Py_XDECREF(self->defaults);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* A Lean stands in for general: what it lacks (__self__, __name__, ...) is
   general's, and its __doc__ and __wrapped__ (what inspect.signature and
   help() read) are general's too. */
static PyObject *
Lean_getattro(PyObject *self, PyObject *name)
{
    PyObject *found = PyObject_GenericGetAttr(self, name);
    if (found != NULL || !PyErr_ExceptionMatches(PyExc_AttributeError)) return found;
    PyErr_Clear();
    return PyObject_GetAttr(((Lean *)self)->general, name);
}

static PyObject *
Lean_get_doc(Lean *self, void *closure)
{
    return PyObject_GetAttrString(self->general, "__doc__");
}

static PyObject *
Lean_get_wrapped(Lean *self, void *closure)
{
    Py_INCREF(self->general);
    return self->general;
}

static PyObject *
Lean_repr(Lean *self)
{
    return PyUnicode_FromFormat("<C call path of %R>", self->general);
}

static PyGetSetDef Lean_getset[] = {
    {"__doc__", (getter)Lean_get_doc, NULL, NULL, NULL},
    {"__wrapped__", (getter)Lean_get_wrapped, NULL, NULL, NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyTypeObject LeanType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "finite_screw.evaluators._fastcall.Lean",
    .tp_basicsize = sizeof(Lean),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_VECTORCALL | Py_TPFLAGS_HAVE_GC,
    .tp_vectorcall_offset = offsetof(Lean, vectorcall),
    .tp_call = PyVectorcall_Call,
    .tp_new = Lean_new,
    .tp_traverse = (traverseproc)Lean_traverse,
    .tp_clear = (inquiry)Lean_clear,
    .tp_dealloc = (destructor)Lean_dealloc,
    .tp_getattro = Lean_getattro,
    .tp_getset = Lean_getset,
    .tp_repr = (reprfunc)Lean_repr,
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_fastcall",
    "A call path below numba's dispatcher (see the comment atop _fastcall.c).", -1, NULL};

PyMODINIT_FUNC
PyInit__fastcall(void)
{
    import_array();
    if (PyType_Ready(&KernelType) < 0 || PyType_Ready(&LeanType) < 0) return NULL;
    PyObject *mod = PyModule_Create(&module);
    if (mod == NULL) return NULL;
    Py_INCREF(&KernelType);
    if (PyModule_AddObject(mod, "Kernel", (PyObject *)&KernelType) < 0) { Py_DECREF(&KernelType); Py_DECREF(mod); return NULL; }
    Py_INCREF(&LeanType);
    if (PyModule_AddObject(mod, "Lean", (PyObject *)&LeanType) < 0) { Py_DECREF(&LeanType); Py_DECREF(mod); return NULL; }
    return mod;
}

/* C-variadic entry points of the OpenFX parameter and message suites, forwarding to Rust.
 * Stable Rust can call variadic functions but not define them. Types are kept opaque (void*) so
 * this file needs no OpenFX header; the layout of the arguments follows ofxParam.h/ofxMessage.h. */
#include <stdarg.h>
#include <stdio.h>

/* Implemented in Rust (tests/host/src/suites.rs). kind: 0 int-valued (int, bool, choice),
 * 1 double-valued, 2 string, 3 no value (push button, group, page). */
extern int sg_rust_param_shape(void *param, int *kind, int *dims);
extern int sg_rust_param_get(void *param, int has_time, double time, double *d, int *i, const char **s);
extern int sg_rust_param_set(void *param, int has_time, double time, const double *d, const int *i, const char *s);
extern int sg_rust_param_derivative(void *param, double time, double *d);
extern int sg_rust_param_integral(void *param, double t1, double t2, double *d);
extern int sg_rust_message(void *handle, const char *type, const char *id, const char *text, int persistent);

#define ERR_UNKNOWN 3

static int get_common(void *param, int has_time, double time, va_list ap) {
    int kind = 3, dims = 0;
    int st = sg_rust_param_shape(param, &kind, &dims);
    if (st != 0) return st;
    double d[4] = {0, 0, 0, 0};
    int iv[4] = {0, 0, 0, 0};
    const char *s = 0;
    st = sg_rust_param_get(param, has_time, time, d, iv, &s);
    if (st != 0) return st;
    for (int k = 0; k < dims && k < 4; ++k) {
        if (kind == 0) { int *p = va_arg(ap, int *); if (p) *p = iv[k]; }
        else if (kind == 1) { double *p = va_arg(ap, double *); if (p) *p = d[k]; }
        else if (kind == 2) { const char **p = va_arg(ap, const char **); if (p) *p = s; }
    }
    return 0;
}

static int set_common(void *param, int has_time, double time, va_list ap) {
    int kind = 3, dims = 0;
    int st = sg_rust_param_shape(param, &kind, &dims);
    if (st != 0) return st;
    double d[4] = {0, 0, 0, 0};
    int iv[4] = {0, 0, 0, 0};
    const char *s = 0;
    for (int k = 0; k < dims && k < 4; ++k) {
        if (kind == 0) iv[k] = va_arg(ap, int);
        else if (kind == 1) d[k] = va_arg(ap, double);
        else if (kind == 2) s = va_arg(ap, const char *);
    }
    if (kind == 3) return ERR_UNKNOWN;
    return sg_rust_param_set(param, has_time, time, d, iv, s);
}

int sg_param_get_value(void *param, ...) {
    va_list ap; va_start(ap, param);
    int st = get_common(param, 0, 0.0, ap);
    va_end(ap); return st;
}

int sg_param_get_value_at_time(void *param, double time, ...) {
    va_list ap; va_start(ap, time);
    int st = get_common(param, 1, time, ap);
    va_end(ap); return st;
}

int sg_param_set_value(void *param, ...) {
    va_list ap; va_start(ap, param);
    int st = set_common(param, 0, 0.0, ap);
    va_end(ap); return st;
}

int sg_param_set_value_at_time(void *param, double time, ...) {
    va_list ap; va_start(ap, time);
    int st = set_common(param, 1, time, ap);
    va_end(ap); return st;
}

/* Derivative and integral both fill the param's doubles from a Rust helper. */
static int get_doubles(void *param, int st_fill, const double *d, va_list ap) {
    int kind = 3, dims = 0;
    int st = sg_rust_param_shape(param, &kind, &dims);
    if (st != 0) return st;
    if (kind != 1) return ERR_UNKNOWN;
    for (int k = 0; k < dims && k < 4; ++k) { double *p = va_arg(ap, double *); if (p) *p = d[k]; }
    return st_fill;
}

int sg_param_get_derivative(void *param, double time, ...) {
    double d[4] = {0, 0, 0, 0};
    int st = sg_rust_param_derivative(param, time, d);
    va_list ap; va_start(ap, time);
    st = get_doubles(param, st, d, ap);
    va_end(ap); return st;
}

int sg_param_get_integral(void *param, double t1, double t2, ...) {
    double d[4] = {0, 0, 0, 0};
    int st = sg_rust_param_integral(param, t1, t2, d);
    va_list ap; va_start(ap, t2);
    st = get_doubles(param, st, d, ap);
    va_end(ap); return st;
}

static int message_common(void *handle, const char *type, const char *id, const char *fmt, va_list ap, int persistent) {
    char buf[4096];
    if (!fmt) fmt = "";
    vsnprintf(buf, sizeof buf, fmt, ap);
    return sg_rust_message(handle, type, id, buf, persistent);
}

int sg_message(void *handle, const char *type, const char *id, const char *fmt, ...) {
    va_list ap; va_start(ap, fmt);
    int st = message_common(handle, type, id, fmt, ap, 0);
    va_end(ap); return st;
}

int sg_set_persistent_message(void *handle, const char *type, const char *id, const char *fmt, ...) {
    va_list ap; va_start(ap, fmt);
    int st = message_common(handle, type, id, fmt, ap, 1);
    va_end(ap); return st;
}

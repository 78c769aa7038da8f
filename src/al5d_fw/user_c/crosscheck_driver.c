/*
 * crosscheck_driver.c - array loops of `al5d-fw crosscheck` around the user's functions.
 *
 * Built as its own shared library; the functions of crosscheck.h are passed in as pointers
 * (taken from the user's library), so a missing one never stops the others from loading.
 * Each loop calls the scalar function once per element, in order.
 */
#include <stddef.h>
#include <stdint.h>

typedef int16_t (*xc_trig_fn)(int16_t);
typedef uint16_t (*xc_atan2_fn)(int, int);
typedef int32_t (*xc_sqrt_fn)(float, float *);
typedef int (*xc_inverse_fn)(const int32_t *, int32_t, int, int, int32_t *);
typedef void (*xc_forward_fn)(const int32_t *, int, int32_t *);
typedef int32_t (*xc_pwm_fn)(int, int32_t);

void xc_trig_n(xc_trig_fn f, const int16_t *x, int16_t *out, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        out[i] = f(x[i]);
    }
}

void xc_atan2_n(xc_atan2_fn f, const int *x, const int *y, uint16_t *out, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        out[i] = f(x[i], y[i]);
    }
}

void xc_sqrt_n(xc_sqrt_fn f, const float *in, float *out, int32_t *status, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        out[i] = 0.0f;
        status[i] = f(in[i], &out[i]);
    }
}

/* q is zeroed before each call; it is compared only where the status is 0. */
void xc_inverse_n(xc_inverse_fn f, const int32_t *pose, const int32_t *prev, size_t n,
                  int sine, int atan_profile, int32_t *q, int32_t *status)
{
    size_t i;
    int k;
    for (i = 0; i < n; i++) {
        for (k = 0; k < 6; k++) {
            q[6 * i + k] = 0;
        }
        status[i] = f(pose + 6 * i, prev[i], sine, atan_profile, q + 6 * i);
    }
}

void xc_forward_n(xc_forward_fn f, const int32_t *q, size_t n, int sine, int32_t *pose)
{
    size_t i;
    for (i = 0; i < n; i++) {
        f(q + 6 * i, sine, pose + 6 * i);
    }
}

void xc_pwm_n(xc_pwm_fn f, int joint, const int32_t *value, int32_t *out, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        out[i] = f(joint, value[i]);
    }
}

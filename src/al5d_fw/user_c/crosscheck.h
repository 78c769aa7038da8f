/*
 * crosscheck.h - the functions `al5d-fw crosscheck FILE.c ...` calls (docs/crosscheck.md).
 *
 * These are the scalar entry points of the C twin (tests/c_twin/al5d_fixmath.h and
 * al5d_kinematic.h), declared identically.  The given C files are compiled with this header
 * forced in (-include), so a definition with another signature is a compilation error; a
 * function not defined is reported as missing.  To check firmware sources whose functions
 * have other names, add a small adapter file that defines these names on top of them.
 *
 * Formats (docs/fixed-point.md):
 *   - binary angle: 32768 counts = 2 pi (0x2000 = pi/2); Q15: int16, 32767 ~ +1.0;
 *   - poses {x, y, z, alpha, beta, grip}: int mm and degrees (the wire's int16 values);
 *   - joint vectors {q0..q4, q5}: centidegrees (int32), q5 (gripper) in mm;
 *   - match values: PWM1 counts at 25 MHz (25 per microsecond);
 *   - profiles: sine 0 = cmsis-cubic, 1 = cmsis-linear; atan 0 = lerp, 1 = nolerp.
 */
#ifndef AL5D_CROSSCHECK_H
#define AL5D_CROSSCHECK_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Optional: called once after loading, if defined (e.g. to build tables). */
void twin_init(void);

/* Q15 sine / cosine of an int16 binary angle (FIXMATH.md 1 and 2); every int16 input is
 * checked, including the cubic profile's clamped x <= -128. */
int16_t twin_sin_q15_cubic(int16_t x);
int16_t twin_cos_q15_cubic(int16_t x);
int16_t twin_sin_q15_linear(int16_t x);
int16_t twin_cos_q15_linear(int16_t x);

/* atan2Lookup(x, y): binary angle 0..0x7FFF of the vector (x, y), |x|, |y| < 2^19
 * (FIXMATH.md 3), with and without the interpolation. */
uint16_t twin_atan2_lookup(int x, int y);
uint16_t twin_atan2_lookup_nolerp(int x, int y);

/* arm_sqrt_f32: *out = sqrtf(in) and 0 if in > 0, else *out = 0.0f and -1. */
int32_t twin_sqrt_f32(float in, float *out);

/* Inverse kinematics of pose[6]; prev_q0 (centidegrees) is kept on the z axis.  Returns 0
 * and fills q[6] if reachable, else 1 + the index of the failed check: 1 grip, 2 l == 0,
 * 3 too far, 4 too close, 5..9 q0..q4 out of range (q is then not compared). */
int twin_kin_inverse(const int32_t pose[6], int32_t prev_q0, int sine,
                     int atan_profile, int32_t q[6]);

/* Forward kinematics of q[6] (within the joint ranges): pose[6]. */
void twin_kin_forward(const int32_t q[6], int sine, int32_t pose[6]);

/* PWM match count of joint 0..5 at value (centidegrees; mm for q5), Table 5. */
int32_t twin_pwm_match(int joint, int32_t value);

#ifdef __cplusplus
}
#endif

#endif /* AL5D_CROSSCHECK_H */

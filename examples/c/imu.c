/*
 * The paper scenario with the pitch from a raw IMU, through twmr's C API
 * (twmr_controller_tick_imu): the controller is given what a robot's
 * sensors give, the encoders' channels (the wheels' travel relative to the
 * body, the yaw and the arm angle, with their rates), a pitch-rate gyro with
 * a constant bias of 0.02 rad/s, and a two-axis accelerometer on the axle;
 * it estimates the pitch and the gyro's bias itself (a complementary filter
 * with a bias state, the accelerometer compensated for the robot's own
 * acceleration). The robot and the loop are those of paper.c (example.h):
 * a 3 kg load the controller's model does not know, 21 s at 1 kHz, RK4 at
 * four substeps per tick.
 *
 * The IMU is the simulator's (twmr.sensing.Imu(), raw output, on the axle):
 * the accelerometer reads the specific force in body axes, from the axle's
 * acceleration over the last tick. The run is Python's
 *     twmr.simulate(dataclasses.replace(twmr.presets.paper(),
 *                                       imu=twmr.sensing.Imu(), gyro_bias=0.02),
 *                   twmr.PfcController())
 * up to the last bits of sin and cos, which here are the C library's and in
 * twmr the libm crate's (tests/test_c_example.py compares the two).
 *
 * Usage: imu [KIND [TORQUES_FILE|- [OPTION=VALUE ...]]], as paper.c's
 * (example.h).
 */
#include <math.h>
#include <stdio.h>

#include "example.h"

/* The gyro's constant bias (rad/s), unknown to the controller. */
#define GYRO_BIAS 0.02

int main(int argc, char **argv) {
    Example e;
    TwmrCommand command;
    const double pi = 2.0 * TWMR_ARM_HORIZONTAL;
    double sq = 0.0, err = 0.0, max_pitch_err = 0.0, v_prev = 0.0;
    double encoders[8], imu[3];
    long k;
    int i, fallen = 0, rc;

    if (example_check(twmr_command_paper(1.0, &command), "command")) return 1;
    if ((rc = example_start(&e, argc, argv, &command)) != 0) return rc;

    for (k = 0; k < e.n_ticks; ++k) {
        const double g = e.robot.gravity, r = e.robot.wheel_radius;
        const double sp = sin(e.x[2]), cp = cos(e.x[2]);
        /* The axle's acceleration over the last tick (0 at the first). */
        const double a = k > 0 ? (e.x[4] - v_prev) / e.ts : 0.0;
        v_prev = e.x[4];
        /* The IMU: the gyro with its bias, the specific force (a - g) in
         * body axes [forward, up the body]. */
        imu[0] = e.x[6] + GYRO_BIAS;
        imu[1] = a * cp - g * sp;
        imu[2] = a * sp + g * cp;
        /* The encoders: the wheels' travel relative to the body (d less
         * what the pitch adds, eq. 1) and its rate; yaw and arm as they
         * are; no pitch (the controller estimates it). */
        for (i = 0; i < 8; ++i) encoders[i] = e.x[i];
        encoders[0] = e.x[0] - r * e.x[2];
        encoders[4] = e.x[4] - r * e.x[6];
        encoders[2] = NAN;
        encoders[6] = imu[0];
        if (example_check(twmr_controller_tick_imu(e.controller, (double)k * e.ts, encoders, imu,
                                                   e.tau),
                          "tick"))
            return 1;
        if (example_ticked(&e)) return 1;
        err = e.x[0] - e.info.d_cmd;
        sq += err * err;
        /* The pitch the controller acted on (its estimate) against the truth. */
        if (fabs(e.info.theta_p - e.x[2]) > max_pitch_err) max_pitch_err = fabs(e.info.theta_p - e.x[2]);
        if (example_advance(&e, &fallen)) return 1;
        if (fallen) {
            ++k;
            break;
        }
    }

    printf("controller            %s\n", e.name);
    printf("ticks                 %ld\n", k);
    printf("rms_position_error    %.6f m\n", sqrt(sq / (double)k));
    printf("final_position_error  %.6f m\n", fabs(err));
    printf("max_pitch_est_error   %.4f deg\n", max_pitch_err * 180.0 / pi);
    printf("gyro_bias_estimate    %.5f rad/s (true %.5f)\n", e.info.gyro_bias, GYRO_BIAS);
    printf("fallen                %d\n", fallen);

    if (example_finish(&e)) return 1;
    return fallen;
}

/*
 * What the C examples (paper.c, samples.c) share: the closed loop of the
 * paper scenario (IV-B) through twmr's C API, without a heap. The true robot
 * carries the 3 kg load (the default parameters) that the controller's model
 * does not know (the observers find it); it starts balanced at rest with the
 * arm horizontal; 21 s at 1 kHz, the plant integrated by RK4 at four
 * substeps per tick, the true robot's motors clamping the torques to its
 * limits. The controller and the plant live in static storage.
 *
 * Command line of both: NAME [pfc|cascade|lqr [TORQUES_FILE]]; TORQUES_FILE
 * receives the torques of every tick as raw native doubles,
 * [tau_r, tau_l, tau_a] per tick.
 *
 * Every function is `static inline`, so that an example which does not use
 * one compiles without a warning.
 */
#ifndef TWMR_EXAMPLE_H
#define TWMR_EXAMPLE_H

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "twmr.h"

/* C99 storage aligned for a double (TWMR_STORAGE_ALIGN is 8). */
static union {
    double align;
    unsigned char bytes[TWMR_CONTROLLER_STORAGE_SIZE];
} controller_storage;
static union {
    double align;
    unsigned char bytes[TWMR_PLANT_STORAGE_SIZE];
} plant_storage;

/* One run of an example. */
typedef struct {
    /* The controller's name on the command line ("pfc" by default). */
    const char *name;
    /* The true robot (the plant's parameters). */
    TwmrRobotParams robot;
    TwmrController *controller;
    TwmrPlant *plant;
    /* The torques file, or NULL. */
    FILE *out;
    /* The state (8 doubles, see twmr.h). */
    double x[8];
    /* The sampling period, the plant's substep (s) and the run's ticks. */
    double ts, dt;
    long n_ticks;
    /* The torques of the last tick (after the motors' clamp) and its
     * internal signals. */
    double tau[3];
    TwmrTickInfo info;
} Example;

/* Clamp to [-lim, lim], NaN to 0: the true robot's motors. */
static inline double example_clamp(double x, double lim) {
    if (x != x) return 0.0;
    return x > lim ? lim : (x < -lim ? -lim : x);
}

/* 0 for TWMR_STATUS_OK; else print what failed and return 1. */
static inline int example_check(TwmrStatus s, const char *what) {
    if (s != TWMR_STATUS_OK) {
        fprintf(stderr, "%s: %s\n", what, twmr_status_message(s));
        return 1;
    }
    return 0;
}

/* Read the command line, build the plant and the controller, put the robot
 * at rest balanced with the arm horizontal and reset the controller with
 * `command`. Returns 0, 1 on an error, 2 on a bad command line. */
static inline int example_start(Example *e, int argc, char **argv, const TwmrCommand *command) {
    TwmrControllerOptions options;
    TwmrRobotParams model;
    double tau_hold[3];

    memset(e, 0, sizeof *e);
    e->name = argc > 1 ? argv[1] : "pfc";
    if (example_check(twmr_controller_options_default(&options), "options")) return 1;
    if (argc > 1) {
        if (strcmp(argv[1], "pfc") == 0) options.kind = TWMR_CONTROLLER_KIND_PFC;
        else if (strcmp(argv[1], "cascade") == 0) options.kind = TWMR_CONTROLLER_KIND_CASCADE;
        else if (strcmp(argv[1], "lqr") == 0) options.kind = TWMR_CONTROLLER_KIND_LQR;
        else {
            fprintf(stderr, "usage: %s [pfc|cascade|lqr [TORQUES_FILE]]\n", argv[0]);
            return 2;
        }
    }
    if (argc > 2 && (e->out = fopen(argv[2], "wb")) == NULL) {
        perror(argv[2]);
        return 1;
    }

    /* The real robot carries the 3 kg load (the default parameters); the
     * controller believes there is none. */
    if (example_check(twmr_robot_params_default(&e->robot), "params")) return 1;
    model = e->robot;
    model.load_mass = 0.0;

    if (example_check(twmr_plant_init(&plant_storage, sizeof plant_storage, &e->robot, &e->plant),
                      "plant"))
        return 1;
    if (example_check(twmr_controller_init(&controller_storage, sizeof controller_storage, &model,
                                           &options, &e->controller),
                      "controller"))
        return 1;
    /* Balanced at rest with the arm horizontal. */
    if (example_check(twmr_plant_equilibrium(e->plant, TWMR_ARM_HORIZONTAL, e->x, tau_hold),
                      "equilibrium"))
        return 1;
    if (example_check(twmr_controller_reset(e->controller, command, e->x), "reset")) return 1;

    e->ts = twmr_controller_ts(e->controller);
    e->dt = e->ts / 4.0;
    e->n_ticks = lround(21.0 / e->ts);
    return 0;
}

/* Tick k at t = k ts: the controller's torques, clamped by the true robot's
 * motors (the controller already keeps to its model's limits, which are the
 * same here), into e->tau, its signals into e->info, the torques to the
 * file. Returns 0, or 1 on an error. */
static inline int example_tick(Example *e, long k) {
    double t = (double)k * e->ts;
    if (example_check(twmr_controller_tick(e->controller, t, e->x, e->tau), "tick")) return 1;
    e->tau[0] = example_clamp(e->tau[0], e->robot.wheel_torque_limit);
    e->tau[1] = example_clamp(e->tau[1], e->robot.wheel_torque_limit);
    e->tau[2] = example_clamp(e->tau[2], e->robot.arm_torque_limit);
    if (example_check(twmr_controller_info(e->controller, &e->info), "info")) return 1;
    if (e->out != NULL && fwrite(e->tau, sizeof e->tau[0], 3, e->out) != 3) {
        perror("write");
        return 1;
    }
    return 0;
}

/* The plant over one tick with e->tau held: four RK4 substeps. Sets
 * *fallen when the pitch is past 75 degrees (or NaN). Returns 0, or 1 on an
 * error. */
static inline int example_advance(Example *e, int *fallen) {
    const double fall_angle = 75.0 * (2.0 * TWMR_ARM_HORIZONTAL) / 180.0;
    int sub;
    for (sub = 0; sub < 4; ++sub) {
        if (example_check(twmr_plant_step(e->plant, e->x, e->tau, 0.0, 0.0, e->dt,
                                          TWMR_INTEGRATOR_RK4, e->x),
                          "plant step"))
            return 1;
    }
    *fallen = isnan(e->x[2]) || fabs(e->x[2]) > fall_angle;
    return 0;
}

/* End the objects' lives and close the torques file. Returns 0, or 1 if the
 * file could not be written. */
static inline int example_finish(Example *e) {
    twmr_controller_drop(e->controller);
    twmr_plant_drop(e->plant);
    if (e->out != NULL && fclose(e->out) != 0) {
        perror("close");
        return 1;
    }
    return 0;
}

#endif /* TWMR_EXAMPLE_H */

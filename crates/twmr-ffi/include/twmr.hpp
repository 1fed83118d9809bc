// twmr.hpp: a small C++11 RAII wrapper over the C API of twmr.h (written by
// hand; twmr.h is generated). No heap and no exceptions: the objects hold
// their storage inline, and construction reports its status through ok() /
// status() instead of throwing, so it also builds with -fno-exceptions.
//
// Thread safety as in twmr.h: one object must not be used from two threads at
// once; distinct objects are independent.
//
//     twmr::Plant plant(robot);
//     twmr::Controller pfc(model, "pfc");       // any kind: "lqr", "mpc", ...
//     pfc.set_option("preset", "offset_free");  // options by name, then reset
//     if (!plant.ok() || !pfc.ok()) { ... twmr_status_message(pfc.status()) ... }
//     pfc.reset(command, x0);
//     TwmrStatus s = pfc.tick(t, x, tau);
#ifndef TWMR_HPP
#define TWMR_HPP

#include "twmr.h"

namespace twmr {

// A controller in storage of its own (TWMR_CONTROLLER_STORAGE_SIZE bytes,
// enough for any kind: 32 KiB; mind it on a small stack, or use the C API
// with twmr_controller_size_for(kind) bytes of your own).
class Controller {
public:
    // A controller of the kind named `kind` ("pfc", "cascade", "lqr", "mpc")
    // with its default options; see twmr_controller_init.
    Controller(const TwmrRobotParams &model, const char *kind = "pfc")
        : handle_(nullptr),
          status_(twmr_controller_init(storage_, sizeof storage_, &model, kind, &handle_)) {}
    ~Controller() { twmr_controller_drop(handle_); }
    Controller(const Controller &) = delete;
    Controller &operator=(const Controller &) = delete;

    // Whether construction succeeded, and its status code.
    bool ok() const { return status_ == TWMR_STATUS_OK; }
    TwmrStatus status() const { return status_; }

    // Options by their Python names, each rebuilding the controller (see
    // twmr_controller_set_option): numbers, flags, whole numbers (a name of
    // its own: an int literal would be ambiguous), names, two numbers.
    TwmrStatus set_option(const char *name, double value) {
        return twmr_controller_set_option(handle_, name, value);
    }
    TwmrStatus set_option(const char *name, bool value) {
        return twmr_controller_set_option_flag(handle_, name, value);
    }
    TwmrStatus set_option_count(const char *name, uint64_t value) {
        return twmr_controller_set_option_count(handle_, name, value);
    }
    TwmrStatus set_option(const char *name, const char *value) {
        return twmr_controller_set_option_name(handle_, name, value);
    }
    TwmrStatus set_option(const char *name, double first, double second) {
        return twmr_controller_set_option_pair(handle_, name, first, second);
    }

    // See twmr_controller_reset: initial is 8 doubles.
    TwmrStatus reset(const TwmrCommand &command, const double *initial) {
        return twmr_controller_reset(handle_, &command, initial);
    }
    // See twmr_controller_tick: measured is 8 doubles, tau_out 3 (N m).
    TwmrStatus tick(double t, const double *measured, double *tau_out) {
        return twmr_controller_tick(handle_, t, measured, tau_out);
    }
    // See twmr_controller_tick_imu: encoders 8 doubles, imu 3
    // [gyro, accel_x, accel_z], tau_out 3.
    TwmrStatus tick_imu(double t, const double *encoders, const double *imu, double *tau_out) {
        return twmr_controller_tick_imu(handle_, t, encoders, imu, tau_out);
    }
    TwmrStatus status_flags(TwmrControllerStatus &out) const {
        return twmr_controller_status(handle_, &out);
    }
    TwmrStatus info(TwmrTickInfo &out) const { return twmr_controller_info(handle_, &out); }
    // The sampling period (s); NaN if construction failed.
    double ts() const { return twmr_controller_ts(handle_); }
    TwmrController *get() { return handle_; }

private:
    alignas(TWMR_STORAGE_ALIGN) unsigned char storage_[TWMR_CONTROLLER_STORAGE_SIZE];
    TwmrController *handle_;
    TwmrStatus status_;
};

// The plant in storage of its own (TWMR_PLANT_STORAGE_SIZE bytes).
class Plant {
public:
    explicit Plant(const TwmrRobotParams &params)
        : handle_(nullptr),
          status_(twmr_plant_init(storage_, sizeof storage_, &params, &handle_)) {}
    ~Plant() { twmr_plant_drop(handle_); }
    Plant(const Plant &) = delete;
    Plant &operator=(const Plant &) = delete;

    bool ok() const { return status_ == TWMR_STATUS_OK; }
    TwmrStatus status() const { return status_; }

    // See twmr_plant_equilibrium: state_out 8 doubles, tau_out 3.
    TwmrStatus equilibrium(double arm_angle, double *state_out, double *tau_out) const {
        return twmr_plant_equilibrium(handle_, arm_angle, state_out, tau_out);
    }
    // See twmr_plant_step (no push); state may alias state_out.
    TwmrStatus step(const double *state, const double *tau, double dt, double *state_out,
                    TwmrIntegrator integrator = TWMR_INTEGRATOR_RK4) const {
        return twmr_plant_step(handle_, state, tau, 0.0, 0.0, dt, integrator, state_out);
    }
    TwmrStatus set_load_mass(double load_mass) {
        return twmr_plant_set_load_mass(handle_, load_mass);
    }
    TwmrPlant *get() { return handle_; }

private:
    alignas(TWMR_STORAGE_ALIGN) unsigned char storage_[TWMR_PLANT_STORAGE_SIZE];
    TwmrPlant *handle_;
    TwmrStatus status_;
};

}  // namespace twmr

#endif  // TWMR_HPP

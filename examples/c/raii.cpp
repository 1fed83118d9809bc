// The paper scenario's first 5 s through the C++ RAII wrapper (twmr.hpp):
// storage inside the objects, no heap, no exceptions. Exits non-zero on an
// error or a fall. Build: g++ -std=c++11 -I crates/twmr-ffi/include
// examples/c/raii.cpp target/release/libtwmr.a -lm -lpthread -ldl
#include <cmath>
#include <cstdio>

#include "twmr.hpp"

int main() {
    TwmrRobotParams robot, model;
    TwmrCommand command;
    twmr_robot_params_default(&robot);
    twmr_command_paper(1.0, &command);
    model = robot;
    model.load_mass = 0.0;  // the 3 kg load is for the observers to find

    twmr::Plant plant(robot);
    // The controller's storage is 32 KiB (enough for any kind): static, not
    // on the stack.
    static twmr::Controller pfc(model, "pfc");
    if (!plant.ok() || !pfc.ok()) {
        std::fprintf(stderr, "init: %s\n", twmr_status_message(pfc.ok() ? plant.status() : pfc.status()));
        return 1;
    }
    // Options by name before the reset: a slower design, and the flag and
    // name setters (a value the option refuses is a status, not a throw).
    if (pfc.set_option("t_clrt", 0.8) != TWMR_STATUS_OK ||
        pfc.set_option("shaping", true) != TWMR_STATUS_OK ||
        pfc.set_option("speed_estimate", "fused") != TWMR_STATUS_OK ||
        pfc.set_option("speed_estimate", "no such estimate") != TWMR_STATUS_INVALID_ARGUMENT)
        return 1;
    double x[8], tau[3];
    if (plant.equilibrium(TWMR_ARM_HORIZONTAL, x, tau) != TWMR_STATUS_OK ||
        pfc.reset(command, x) != TWMR_STATUS_OK)
        return 1;
    const double ts = pfc.ts();
    double sq = 0.0;
    const long n = 5000;
    for (long k = 0; k < n; ++k) {
        TwmrTickInfo info;
        if (pfc.tick(static_cast<double>(k) * ts, x, tau) != TWMR_STATUS_OK) return 1;
        pfc.info(info);
        sq += (x[0] - info.d_cmd) * (x[0] - info.d_cmd);
        for (int s = 0; s < 4; ++s)
            if (plant.step(x, tau, ts / 4.0, x) != TWMR_STATUS_OK) return 1;
        // The simulator's fall test: |theta_p| > 75 degrees (or NaN).
        if (!(std::fabs(x[2]) <= 75.0 * 2.0 * TWMR_ARM_HORIZONTAL / 180.0)) {
            std::fprintf(stderr, "fell at %.3f s\n", static_cast<double>(k) * ts);
            return 1;
        }
    }
    std::printf("raii: %ld ticks, rms_position_error %.6f m, d = %.3f m\n", n,
                std::sqrt(sq / static_cast<double>(n)), x[0]);
    return 0;
}

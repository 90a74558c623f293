// app.cpp: app.c's run through the C++ layer planar2.hpp: the same lines, from
// impgen::planar2::impedance on std::array.
#include <array>
#include <cstdio>

#include "planar2.hpp"
#include "states.h"

namespace arm = impgen::planar2;

int main()
{
    const std::array<arm::real, arm::v0_size> v0{};
    const std::array<arm::real, arm::f_int_size> f_int{};
    for (const auto &state : STATES) {
        std::array<arm::real, arm::q_size> q{};
        std::array<arm::real, arm::qd_size> qd{};
        std::array<arm::real, arm::x0_size> x0{};
        std::array<arm::real, arm::tau_size> tau{};
        for (std::size_t j = 0; j < arm::n; j++) {
            q[j] = static_cast<arm::real>(state[j]);
            qd[j] = static_cast<arm::real>(state[arm::n + j]);
            x0[j] = static_cast<arm::real>(state[2 * arm::n + j]);
        }
        for (auto arrays : {&q, &qd, &x0}) {
            for (arm::real v : *arrays) {
                std::printf("%a ", static_cast<double>(v));
            }
        }
        const arm::Status status = arm::impedance(q, qd, x0, v0, f_int, tau);
        std::printf(": %d %a %a\n", static_cast<int>(status), static_cast<double>(tau[0]),
                    static_cast<double>(tau[1]));
    }
    return 0;
}

// AIDA's physics steps of one control period in one native call, and the minimum-jerk plan
// they track.
//
// AidaWalkEnv._integrate sets the servos' targets, steps MuJoCo and reads the actuator forces
// once per physics step, 20 times a control step, from Python. integrate() does the same calls
// on the same mjModel and mjData (the Python bindings' own, by address) with the same MuJoCo
// library, so the trajectory is the same to the last bit (tests/test_aida_native.py); what goes
// is the interpreter around each step. MuJoCo's warnings still reach the handler the bindings
// installed, so the GIL is kept.
#include <mujoco/mujoco.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

namespace py = pybind11;
using Array = py::array_t<double, py::array::c_style>;

// For k = 0..n-1: ctrl <- controls[k]; mj_step; forces[k] <- actuator_force.
void integrate(std::uintptr_t model, std::uintptr_t data, const Array& controls, Array& forces) {
  const auto* m = reinterpret_cast<const mjModel*>(model);
  auto* d = reinterpret_cast<mjData*>(data);
  if (controls.ndim() != 2 || controls.shape(1) != m->nu) {
    throw std::invalid_argument("native physics: controls must be (steps, nu = " +
                                std::to_string(m->nu) + ")");
  }
  const py::ssize_t n = controls.shape(0);
  if (forces.ndim() != 2 || forces.shape(0) != n || forces.shape(1) != m->nu) {
    throw std::invalid_argument("native physics: forces must be shaped like controls");
  }
  const double* c = controls.data();
  double* f = forces.mutable_data();
  const std::size_t row = sizeof(mjtNum) * m->nu;
  for (py::ssize_t k = 0; k < n; ++k) {
    std::memcpy(d->ctrl, c + k * m->nu, row);
    mj_step(m, d);
    std::memcpy(f + k * m->nu, d->actuator_force, row);
  }
}

// min_jerk_coeffs(x0, v0, a0, xf, T, vf) and then min_jerk_eval(coeffs, T) of
// rewdecomp/envs/aida.py for every joint: the same double operations in the same order (the
// build turns off contraction into fused multiply-adds), so the same numbers. state: (3, n)
// rows x0, v0, a0; consts: T^2, 2 T^3, 2 T^4, 2 T^5 as Python computes them; vf is
// (xf - x0) / T with carry, else 0. Writes coeffs (6, n) and next_state (3, n): x, v, a at T.
void plan(const Array& state, const Array& target, double T, const Array& consts, bool carry,
          Array& coeffs, Array& next_state) {
  const py::ssize_t n = target.size();
  if (state.ndim() != 2 || state.shape(0) != 3 || state.shape(1) != n || coeffs.ndim() != 2 ||
      coeffs.shape(0) != 6 || coeffs.shape(1) != n || next_state.ndim() != 2 ||
      next_state.shape(0) != 3 || next_state.shape(1) != n || consts.size() != 4) {
    throw std::invalid_argument(
        "native physics: plan takes state (3, n), target (n,), 4 constants, coeffs (6, n) and "
        "next_state (3, n)");
  }
  const double* s = state.data();
  const double* xf = target.data();
  const double* k = consts.data();
  const double T2 = k[0], d3 = k[1], d4 = k[2], d5 = k[3];
  double* c = coeffs.mutable_data();
  double* out = next_state.mutable_data();
  for (py::ssize_t i = 0; i < n; ++i) {
    const double x0 = s[i], v0 = s[n + i], a0 = s[2 * n + i];
    const double D = xf[i] - x0;
    const double vf = carry ? (xf[i] - x0) / T : 0.0;
    const double c2 = a0 / 2;
    const double c3 = (20.0 * D - (8.0 * vf + 12.0 * v0) * T - 3.0 * a0 * T2) / d3;
    const double c4 = (-30.0 * D + (14.0 * vf + 16.0 * v0) * T + 3.0 * a0 * T2) / d4;
    const double c5 = (12.0 * D - 6.0 * (vf + v0) * T - a0 * T2) / d5;
    const double row[6] = {x0, v0, c2, c3, c4, c5};
    for (int j = 0; j < 6; ++j) c[j * n + i] = row[j];
    const double t = T;
    out[i] = x0 + t * (v0 + t * (c2 + t * (c3 + t * (c4 + t * c5))));
    out[n + i] = v0 + t * (2.0 * c2 + t * (3.0 * c3 + t * (4.0 * c4 + t * 5.0 * c5)));
    out[2 * n + i] = 2.0 * c2 + t * (6.0 * c3 + t * (12.0 * c4 + t * 20.0 * c5));
  }
}

PYBIND11_MODULE(TORCH_EXTENSION_NAME, mod) {
  mod.def("integrate", &integrate, "n physics steps with per-step controls, recording forces");
  mod.def("plan", &plan, "a control period's minimum-jerk plan and the planner's state at its end");
}

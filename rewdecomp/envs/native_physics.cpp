// AIDA's physics steps of one control period in one native call.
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

PYBIND11_MODULE(TORCH_EXTENSION_NAME, mod) {
  mod.def("integrate", &integrate, "n physics steps with per-step controls, recording forces");
}

// eyeinhand._visp: a small Python binding of ViSP's image-based visual servo (IBVS) for point features.
//
// Built by eyeinhand's catkin build against Debian's libvisp 3.5 (which ships no Python bindings).
// The API is numpy in, numpy out: pixels (u = column, v = row) and depths in metres go in; ViSP does the
// pixel -> metre conversion (vpFeatureBuilder with vpCameraParameters, perspective projection without
// distortion, paper eq. 8-9), builds the point-feature interaction matrices (vpFeaturePoint, eq. 7) and
// computes the eye-in-hand control law v = -lambda L^+ (s - s*) (vpServo EYEINHAND_CAMERA, eq. 1).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <visp3/core/vpCameraParameters.h>
#include <visp3/core/vpConfig.h>
#include <visp3/core/vpException.h>
#include <visp3/core/vpImagePoint.h>
#include <visp3/visual_features/vpFeatureBuilder.h>
#include <visp3/visual_features/vpFeaturePoint.h>
#include <visp3/vs/vpAdaptiveGain.h>
#include <visp3/vs/vpServo.h>

#include <cmath>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace py = pybind11;

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// Check an (N, 2) pixel array and an (N,) depth array; returns N.
std::size_t check_points(const Array &uv, const Array &depth_m, const char *what) {
  if (uv.ndim() != 2 || uv.shape(1) != 2 || uv.shape(0) < 1) {
    throw std::invalid_argument(std::string(what) + ": pixels must have shape (N, 2) with N >= 1");
  }
  const auto n = static_cast<std::size_t>(uv.shape(0));
  if (depth_m.ndim() != 1 || static_cast<std::size_t>(depth_m.shape(0)) != n) {
    throw std::invalid_argument(std::string(what) + ": depths must have shape (N,) matching the pixels");
  }
  auto p = uv.unchecked<2>();
  auto z = depth_m.unchecked<1>();
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(p(i, 0)) || !std::isfinite(p(i, 1))) {
      throw std::invalid_argument(std::string(what) + ": pixel coordinates must be finite");
    }
    if (!std::isfinite(z(i)) || z(i) <= 0.0) {
      throw std::invalid_argument(std::string(what) + ": depths must be finite and > 0 m");
    }
  }
  return n;
}

py::array_t<double> to_numpy(const vpColVector &v) {
  py::array_t<double> out(static_cast<py::ssize_t>(v.getRows()));
  auto o = out.mutable_unchecked<1>();
  for (unsigned int i = 0; i < v.getRows(); ++i) o(i) = v[i];
  return out;
}

py::array_t<double> to_numpy(const vpMatrix &m) {
  py::array_t<double> out({static_cast<py::ssize_t>(m.getRows()), static_cast<py::ssize_t>(m.getCols())});
  auto o = out.mutable_unchecked<2>();
  for (unsigned int r = 0; r < m.getRows(); ++r)
    for (unsigned int c = 0; c < m.getCols(); ++c) o(r, c) = m[r][c];
  return out;
}

vpServo::vpServoIteractionMatrixType parse_interaction(const std::string &name) {
  if (name == "current") return vpServo::CURRENT;
  if (name == "desired") return vpServo::DESIRED;
  if (name == "mean") return vpServo::MEAN;
  throw std::invalid_argument("interaction must be one of current, desired, mean; got '" + name + "'");
}

// One IBVS task: N current point features and their N desired values, gain, interaction matrix type.
class Servo {
public:
  Servo(double px, double py, double u0, double v0) {
    if (!(std::isfinite(px) && std::isfinite(py) && std::isfinite(u0) && std::isfinite(v0)) || px <= 0.0 ||
        py <= 0.0) {
      throw std::invalid_argument("camera: px, py must be finite and > 0 px, u0, v0 finite");
    }
    cam_.initPersProjWithoutDistortion(px, py, u0, v0);
    gain_.initFromConstant(0.3);
  }

  void set_constant_gain(double lambda) {
    if (!std::isfinite(lambda) || lambda <= 0.0) throw std::invalid_argument("lambda must be finite and > 0");
    gain_.initFromConstant(lambda);
    if (task_) task_->setLambda(gain_);
  }

  void set_adaptive_gain(double gain_at_zero, double gain_at_infinity, double slope_at_zero) {
    if (!(std::isfinite(gain_at_zero) && std::isfinite(gain_at_infinity) && std::isfinite(slope_at_zero)) ||
        gain_at_infinity <= 0.0 || gain_at_zero <= gain_at_infinity || slope_at_zero <= 0.0) {
      throw std::invalid_argument("adaptive gain needs gain_at_zero > gain_at_infinity > 0 and slope_at_zero > 0");
    }
    gain_.initStandard(gain_at_zero, gain_at_infinity, slope_at_zero);
    if (task_) task_->setLambda(gain_);
  }

  void set_interaction(const std::string &name) {
    interaction_ = parse_interaction(name);
    interaction_name_ = name;
    rebuild();
  }

  void set_pseudo_inverse_threshold(double threshold) {
    if (!std::isfinite(threshold) || threshold < 0.0) throw std::invalid_argument("threshold must be >= 0");
    threshold_ = threshold;
    if (task_) task_->setPseudoInverseThreshold(threshold_);
  }

  // Desired features s* from pixels and their depths Z* (Z* is used by the desired and mean matrices).
  void set_desired(const Array &uv, const Array &depth_m) {
    const std::size_t n = check_points(uv, depth_m, "set_desired");
    auto p = uv.unchecked<2>();
    auto z = depth_m.unchecked<1>();
    desired_.clear();
    current_.clear();
    for (std::size_t i = 0; i < n; ++i) {
      desired_.emplace_back(new vpFeaturePoint());
      current_.emplace_back(new vpFeaturePoint());
      // vpImagePoint is (i, j) = (row, column) = (v, u)
      vpFeatureBuilder::create(*desired_.back(), cam_, vpImagePoint(p(i, 1), p(i, 0)));
      desired_.back()->set_Z(z(i));
      current_.back()->buildFrom(desired_.back()->get_x(), desired_.back()->get_y(), z(i));
    }
    rebuild();
  }

  // One control-law call. Returns (v (6,), e = s - s* (2N,), L (2N, 6) as used by the law, lambda used).
  py::tuple compute(const Array &uv, const Array &depth_m) {
    if (!task_) throw std::logic_error("compute: call set_desired first");
    const std::size_t n = check_points(uv, depth_m, "compute");
    if (n != current_.size()) {
      std::ostringstream msg;
      msg << "compute: got " << n << " point(s) but the task has " << current_.size();
      throw std::invalid_argument(msg.str());
    }
    auto p = uv.unchecked<2>();
    auto z = depth_m.unchecked<1>();
    for (std::size_t i = 0; i < n; ++i) {
      vpFeatureBuilder::create(*current_[i], cam_, vpImagePoint(p(i, 1), p(i, 0)));
      current_[i]->set_Z(z(i));
    }
    const vpColVector v = task_->computeControlLaw();
    return py::make_tuple(to_numpy(v), to_numpy(task_->getError()), to_numpy(task_->getInteractionMatrix()),
                          task_->lambda.getLastValue());
  }

  // lambda(|e|_inf) of the configured gain.
  double gain(double error_inf_norm) const { return gain_.value_const(error_inf_norm); }

  // Pixel -> normalised image coordinates as ViSP converts them (vpFeatureBuilder + vpCameraParameters).
  py::array_t<double> to_normalized(const Array &uv) const {
    if (uv.ndim() != 2 || uv.shape(1) != 2) throw std::invalid_argument("to_normalized: pixels must be (N, 2)");
    auto p = uv.unchecked<2>();
    py::array_t<double> out({uv.shape(0), static_cast<py::ssize_t>(2)});
    auto o = out.mutable_unchecked<2>();
    vpFeaturePoint f;
    for (py::ssize_t i = 0; i < uv.shape(0); ++i) {
      vpFeatureBuilder::create(f, cam_, vpImagePoint(p(i, 1), p(i, 0)));
      o(i, 0) = f.get_x();
      o(i, 1) = f.get_y();
    }
    return out;
  }

  std::string interaction() const { return interaction_name_; }
  std::size_t num_points() const { return current_.size(); }

private:
  void rebuild() {
    if (desired_.empty()) return;
    task_.reset(new vpServo());
    task_->setServo(vpServo::EYEINHAND_CAMERA);
    task_->setInteractionMatrixType(interaction_, vpServo::PSEUDO_INVERSE);
    task_->setLambda(gain_);
    task_->setPseudoInverseThreshold(threshold_);
    for (std::size_t i = 0; i < current_.size(); ++i) task_->addFeature(*current_[i], *desired_[i]);
  }

  vpCameraParameters cam_;
  vpAdaptiveGain gain_;
  vpServo::vpServoIteractionMatrixType interaction_ = vpServo::CURRENT;
  std::string interaction_name_ = "current";
  double threshold_ = 1e-6;
  std::vector<std::unique_ptr<vpFeaturePoint>> current_, desired_;  // vpServo keeps pointers: stable addresses
  std::unique_ptr<vpServo> task_;
};

}  // namespace

PYBIND11_MODULE(_visp, m) {
  m.doc() = "ViSP 3.x image-based visual servoing of point features (vpServo EYEINHAND_CAMERA), numpy in/out";
  m.attr("visp_version") = std::to_string(VISP_VERSION_MAJOR) + "." + std::to_string(VISP_VERSION_MINOR) + "." +
                           std::to_string(VISP_VERSION_PATCH);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const vpException &e) {
      PyErr_SetString(PyExc_RuntimeError, (std::string("ViSP: ") + e.getMessage()).c_str());
    }
  });
  py::class_<Servo>(m, "Servo", "One eye-in-hand IBVS task of N point features (ViSP vpServo)")
      .def(py::init<double, double, double, double>(), py::arg("px"), py::arg("py"), py::arg("u0"), py::arg("v0"),
           "Camera intrinsics in pixels: focal lengths px, py and principal point u0 (column), v0 (row)")
      .def("set_constant_gain", &Servo::set_constant_gain, py::arg("lam"))
      .def("set_adaptive_gain", &Servo::set_adaptive_gain, py::arg("gain_at_zero"), py::arg("gain_at_infinity"),
           py::arg("slope_at_zero"))
      .def("set_interaction", &Servo::set_interaction, py::arg("name"), "current, desired or mean")
      .def("set_pseudo_inverse_threshold", &Servo::set_pseudo_inverse_threshold, py::arg("threshold"))
      .def("set_desired", &Servo::set_desired, py::arg("uv_px"), py::arg("depth_m"))
      .def("compute", &Servo::compute, py::arg("uv_px"), py::arg("depth_m"),
           "-> (velocity (6,), error (2N,), interaction matrix (2N, 6), lambda)")
      .def("gain", &Servo::gain, py::arg("error_inf_norm"))
      .def("to_normalized", &Servo::to_normalized, py::arg("uv_px"))
      .def_property_readonly("interaction", &Servo::interaction)
      .def_property_readonly("num_points", &Servo::num_points);
}

// Calibration files: Kalibr camchain YAML (docs/design.md, Formats) read and written,
// and the YAML that OpenCV's omnidir calibration sample writes, read.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "corral/perception/camera_model.h"

namespace corral {

struct NamedCamera {
  std::string name;  // "cam0", "cam1", ...
  Camera camera;
};

// Reads every camN entry of a Kalibr camchain (or a sensor.yaml, whose model
// keys sit at the top level; its entry is named "cam0"). Models: omni with
// radtan or none, ds and eucm with none, pinhole with radtan, equidistant
// (Kannala-Brandt, k1..k4) or none; intrinsics [xi, fu, fv, pu, pv] / [xi,
// alpha, fu, fv, pu, pv] / [alpha, beta, fu, fv, pu, pv] / [fu, fv, pu,
// pv]; distortion in distortion_coeffs (Kalibr) or distortion_coefficients;
// optional calibration_rms_px and intrinsics_covariance (CalibrationValid).
// False with "FILE: FIELD: REASON" in *error for anything else.
bool LoadCamchain(const std::filesystem::path& path, std::vector<NamedCamera>* cameras,
                  std::string* error);

// The calibration keys of docs/design.md, Formats (calibration_rms_px when
// known, intrinsics_covariance as one list per row when known), each line
// starting with `indent`: what CamchainYaml writes into every camN entry
// and what a sensor.yaml holds at its top level. Empty when nothing is known.
std::string CalibrationYaml(const CameraCalibration& calibration, const std::string& indent);

// A sensor.yaml's text with `camera` in it: the top-level model and
// calibration keys (camera_model, intrinsics, distortion_model,
// distortion_coeffs, distortion_coefficients, resolution,
// calibration_rms_px, intrinsics_covariance; each with its continuation
// lines) taken out, every other line (T_BS, rate_hz, comments) kept as it
// is, and the camera's keys appended as CamchainYaml writes them.
std::string SensorYamlWithCamera(const std::string& sensor_text, const Camera& camera);

// The camchain text of `cameras` (intrinsics written to 17 significant
// digits, so a load gives back the same doubles).
std::string CamchainYaml(const std::vector<NamedCamera>& cameras);

// Writes CamchainYaml atomically: a temporary file in the same folder,
// renamed over `path` only once it is complete. False with the reason.
bool SaveCamchain(const std::filesystem::path& path, const std::vector<NamedCamera>& cameras,
                  std::string* error);

// Reads the output of opencv_contrib's omni_calibration sample written as
// YAML (`%YAML:1.0` header, `!!opencv-matrix` nodes camera_matrix and
// distortion_coefficients, scalar xi) into a unified camera; the size comes
// from image_width / image_height when present. A camera matrix with skew is
// refused: the unified model here, like Kalibr's, has none.
bool LoadOpencvOmnidirYaml(const std::filesystem::path& path, Camera* camera, std::string* error);

// Writes `text` to `path` atomically (temporary file + rename).
bool WriteFileAtomically(const std::filesystem::path& path, const std::string& text,
                         std::string* error);

}  // namespace corral

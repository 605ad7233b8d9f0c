// Kalibr camchain YAML and OpenCV omnidir sample YAML, read with yaml-cpp.
#include "corral/perception/camchain.h"

#include <sys/stat.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace corral {
namespace {

namespace fs = std::filesystem;

std::string Format(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}

// Thrown inside the readers, turned into the `error` string at their edge.
struct FileError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void Fail(const YAML::Node& at, const std::string& field,
                         const std::string& reason) const {
    Fail(at, field + ": " + reason);
  }

  // `message` is "FIELD: REASON".
  [[noreturn]] void Fail(const YAML::Node& at, const std::string& message) const {
    std::string where = file_;
    const YAML::Mark mark = at.IsDefined() ? at.Mark() : YAML::Mark::null_mark();
    if (mark.line >= 0)
      where += ":" + std::to_string(mark.line + 1) + ":" + std::to_string(mark.column + 1);
    throw FileError(where + ": " + message);
  }

  YAML::Node Required(const YAML::Node& map, const std::string& key,
                      const std::string& prefix) const {
    const YAML::Node node = map[key];
    if (!node) Fail(map, prefix + key, "missing");
    return node;
  }

  std::string String(const YAML::Node& node, const std::string& field) const {
    if (!node.IsScalar()) Fail(node, field, "expected a string");
    return node.as<std::string>();
  }

  double Number(const YAML::Node& node, const std::string& field) const {
    if (!node.IsScalar()) Fail(node, field, "expected a number");
    try {
      const double v = node.as<double>();
      if (!std::isfinite(v)) Fail(node, field, "not finite");
      return v;
    } catch (const YAML::BadConversion&) {
      Fail(node, field, "expected a number, got '" + node.as<std::string>() + "'");
    }
  }

  int Integer(const YAML::Node& node, const std::string& field) const {
    if (!node.IsScalar()) Fail(node, field, "expected an integer");
    try {
      return node.as<int>();
    } catch (const YAML::BadConversion&) {
      Fail(node, field, "expected an integer, got '" + node.as<std::string>() + "'");
    }
  }

  std::vector<double> Numbers(const YAML::Node& node, const std::string& field, size_t size) const {
    if (!node.IsSequence())
      Fail(node, field, "expected a list of " + std::to_string(size) + " numbers");
    if (node.size() != size) {
      Fail(node, field,
           "expected " + std::to_string(size) + " numbers, got " + std::to_string(node.size()));
    }
    std::vector<double> v;
    for (size_t i = 0; i < node.size(); ++i) {
      v.push_back(Number(node[i], field + "[" + std::to_string(i) + "]"));
    }
    return v;
  }

  // An `!!opencv-matrix` node: {rows, cols, dt, data}, row-major.
  std::vector<double> OpencvMatrix(const YAML::Node& node, const std::string& field, int* rows,
                                   int* cols) const {
    if (!node.IsMap()) Fail(node, field, "expected an !!opencv-matrix");
    *rows = Integer(Required(node, "rows", field + "."), field + ".rows");
    *cols = Integer(Required(node, "cols", field + "."), field + ".cols");
    if (*rows < 0 || *cols < 0) Fail(node, field, "negative size");
    return Numbers(Required(node, "data", field + "."), field + ".data",
                   static_cast<size_t>(*rows) * static_cast<size_t>(*cols));
  }

  Camera ParseCamera(const YAML::Node& cam, const std::string& prefix) const {
    if (!cam.IsMap()) Fail(cam, prefix.empty() ? "(root)" : prefix, "expected a map");
    const std::string p = prefix.empty() ? "" : prefix + ".";
    const std::string model = String(Required(cam, "camera_model", p), p + "camera_model");
    std::string distortion = "none";
    if (const YAML::Node d = cam["distortion_model"]) {
      distortion = String(d, p + "distortion_model");
    }
    // Kalibr's key, or that of docs/design.md, Formats.
    const YAML::Node kalibr_coeffs = cam["distortion_coeffs"];
    const bool kalibr_key = kalibr_coeffs.IsDefined();
    const YAML::Node coeffs = kalibr_key ? kalibr_coeffs : cam["distortion_coefficients"];
    const std::string coeffs_field =
        p + (kalibr_key ? "distortion_coeffs" : "distortion_coefficients");
    std::vector<double> k(4, 0.0);
    if (distortion == "radtan" || distortion == "equidistant") {
      if (!coeffs) {
        Fail(cam, p + "distortion_coeffs", "missing (distortion_model is " + distortion + ")");
      }
      k = Numbers(coeffs, coeffs_field, 4);
    } else if (distortion != "none") {
      Fail(cam["distortion_model"], p + "distortion_model",
           "unsupported '" + distortion + "' (supported: radtan, equidistant, none)");
    }
    if (distortion == "equidistant" && model != "pinhole") {
      Fail(cam["distortion_model"], p + "distortion_model",
           "equidistant goes with camera_model pinhole, got " + model);
    }
    const YAML::Node intrinsics = Required(cam, "intrinsics", p);
    Camera camera;
    std::vector<double> v;  // Kalibr's intrinsics, the principal point last
    if (model == "omni") {
      v = Numbers(intrinsics, p + "intrinsics", 5);
      UnifiedCamera<double>::Params params;
      params << v[0], v[1], v[2], v[3], v[4], k[0], k[1], k[2], k[3];
      camera.model = UnifiedCamera<double>(params);
    } else if (model == "ds") {
      if (distortion != "none") {
        Fail(cam["distortion_model"], p + "distortion_model", "ds takes none, got " + distortion);
      }
      v = Numbers(intrinsics, p + "intrinsics", 6);
      camera.model = DoubleSphereCamera<double>(
          Eigen::Map<const DoubleSphereCamera<double>::Params>(v.data()));
    } else if (model == "eucm") {
      if (distortion != "none") {
        Fail(cam["distortion_model"], p + "distortion_model", "eucm takes none, got " + distortion);
      }
      v = Numbers(intrinsics, p + "intrinsics", 6);
      camera.model = EucmCamera<double>(Eigen::Map<const EucmCamera<double>::Params>(v.data()));
    } else if (model == "pinhole") {
      v = Numbers(intrinsics, p + "intrinsics", 4);
      if (distortion == "equidistant") {
        KannalaBrandtCamera<double>::Params params;
        params << v[0], v[1], v[2], v[3], k[0], k[1], k[2], k[3];
        camera.model = KannalaBrandtCamera<double>(params);
      } else {
        PinholeRadtanCamera<double>::Params params;
        params << v[0], v[1], v[2], v[3], k[0], k[1], k[2], k[3];
        camera.model = PinholeRadtanCamera<double>(params);
      }
    } else {
      Fail(cam["camera_model"], p + "camera_model",
           "unsupported '" + model + "' (supported: omni, ds, eucm, pinhole)");
    }
    std::string why;
    if (!ParamsValid(camera.model, &why)) Fail(intrinsics, p + "intrinsics", why);
    if (const YAML::Node res = cam["resolution"]) {
      const std::vector<double> wh = Numbers(res, p + "resolution", 2);
      if (!(wh[0] >= 1 && wh[1] >= 1 && wh[0] == std::floor(wh[0]) && wh[1] == std::floor(wh[1]))) {
        Fail(res, p + "resolution", "expected two positive integers [width, height]");
      }
      camera.width = static_cast<int>(wh[0]);
      camera.height = static_cast<int>(wh[1]);
      // The optical axis meets the image: a principal point outside it is a
      // calibration of another resolution or a swapped pair.
      const double pu = v[v.size() - 2], pv = v.back();
      if (!(pu >= 0 && pu <= wh[0] && pv >= 0 && pv <= wh[1])) {
        Fail(intrinsics, p + "intrinsics",
             "principal point (" + Format(pu) + ", " + Format(pv) + ") px is off the " +
                 std::to_string(camera.width) + "x" + std::to_string(camera.height) +
                 " image of resolution");
      }
    }
    camera.calibration = ParseCalibration(cam, p, static_cast<int>(camera.Params().size()));
    return camera;
  }

  // calibration_rms_px and intrinsics_covariance (a list of rows), both
  // optional.
  CameraCalibration ParseCalibration(const YAML::Node& cam, const std::string& p,
                                     int num_params) const {
    CameraCalibration c;
    if (const YAML::Node rms = cam["calibration_rms_px"]) {
      c.rms_px = Number(rms, p + "calibration_rms_px");
      if (!(c.rms_px >= 0)) Fail(rms, p + "calibration_rms_px", "must be >= 0 [pixel]");
    }
    const YAML::Node cov = cam["intrinsics_covariance"];
    if (!cov) return c;
    const std::string field = p + "intrinsics_covariance";
    const size_t n = static_cast<size_t>(num_params);
    if (!cov.IsSequence() || cov.size() != n) {
      Fail(cov, field,
           "expected " + std::to_string(n) + " rows of " + std::to_string(n) +
               " numbers (one per parameter: intrinsics, then distortion coefficients)");
    }
    c.covariance.resize(num_params, num_params);
    for (size_t i = 0; i < n; ++i) {
      const std::vector<double> row = Numbers(cov[i], field + "[" + std::to_string(i) + "]", n);
      for (size_t j = 0; j < n; ++j) c.covariance(i, j) = row[j];
    }
    std::string why;
    if (!CalibrationValid(c, num_params, &why)) Fail(cov, p + why);
    return c;
  }

 private:
  std::string file_;
};

std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path.string() + ": cannot read: " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

YAML::Node ParseYaml(const std::string& text, const std::string& file) {
  try {
    return YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw FileError(file + ":" + std::to_string(e.mark.line + 1) + ":" +
                    std::to_string(e.mark.column + 1) + ": YAML syntax error: " + e.msg);
  }
}

std::string List(const Eigen::VectorXd& v, int begin, int count) {
  std::string s = "[";
  for (int i = 0; i < count; ++i) s += (i ? ", " : "") + Format(v[begin + i]);
  return s + "]";
}

}  // namespace

bool LoadCamchain(const fs::path& path, std::vector<NamedCamera>* cameras, std::string* error) {
  try {
    const std::string file = path.string();
    const YAML::Node root = ParseYaml(ReadText(path), file);
    Reader reader(file);
    if (!root.IsMap()) reader.Fail(root, "(root)", "expected a map of cam0, cam1, ...");
    std::vector<NamedCamera> result;
    if (root["camera_model"]) {  // a sensor.yaml: one camera at the top level
      result.push_back({"cam0", reader.ParseCamera(root, "")});
    } else {
      for (int i = 0;; ++i) {
        const std::string name = "cam" + std::to_string(i);
        const YAML::Node cam = root[name];
        if (!cam) break;
        result.push_back({name, reader.ParseCamera(cam, name)});
      }
      if (result.empty()) reader.Fail(root, "cam0", "missing");
    }
    *cameras = std::move(result);
    return true;
  } catch (const FileError& e) {
    *error = e.what();
    return false;
  }
}

std::string CalibrationYaml(const CameraCalibration& calibration, const std::string& indent) {
  std::string out;
  if (calibration.rms_px >= 0) {
    out += indent + "calibration_rms_px: " + Format(calibration.rms_px) + "\n";
  }
  const Eigen::MatrixXd& c = calibration.covariance;
  if (c.size()) {
    out += indent + "intrinsics_covariance:\n";
    for (Eigen::Index i = 0; i < c.rows(); ++i) {
      out += indent + "  - " + List(c.row(i).transpose(), 0, static_cast<int>(c.cols())) + "\n";
    }
  }
  return out;
}

namespace {

// One camera's keys (model, intrinsics, distortion, resolution,
// calibration), each line starting with `indent`.
std::string CameraYaml(const Camera& c, const std::string& indent) {
  const Eigen::VectorXd p = c.Params();
  // Kalibr names Kannala-Brandt pinhole + equidistant.
  const bool kb = std::holds_alternative<KannalaBrandtCamera<double>>(c.model);
  std::string out = indent + "camera_model: " + std::string(kb ? "pinhole" : c.ModelName()) + "\n";
  int n_intrinsics = 4, n_distortion = 4;
  if (std::holds_alternative<UnifiedCamera<double>>(c.model)) n_intrinsics = 5;
  if (std::holds_alternative<DoubleSphereCamera<double>>(c.model) ||
      std::holds_alternative<EucmCamera<double>>(c.model)) {
    n_intrinsics = 6;
    n_distortion = 0;
  }
  out += indent + "intrinsics: " + List(p, 0, n_intrinsics) + "\n";
  if (n_distortion) {
    // Kalibr reads distortion_coeffs; docs/design.md (Formats) names distortion_coefficients.
    const std::string k = List(p, n_intrinsics, n_distortion);
    out += indent + "distortion_model: " + (kb ? "equidistant" : "radtan") + "\n" + indent +
           "distortion_coeffs: " + k + "\n" + indent + "distortion_coefficients: " + k + "\n";
  } else {
    out += indent + "distortion_model: none\n" + indent + "distortion_coeffs: []\n";
  }
  out +=
      indent + "resolution: [" + std::to_string(c.width) + ", " + std::to_string(c.height) + "]\n";
  return out + CalibrationYaml(c.calibration, indent);
}

}  // namespace

std::string CamchainYaml(const std::vector<NamedCamera>& cameras) {
  std::string out;
  for (const NamedCamera& nc : cameras) out += nc.name + ":\n" + CameraYaml(nc.camera, "  ");
  return out;
}

std::string SensorYamlWithCamera(const std::string& sensor_text, const Camera& camera) {
  static const std::set<std::string> kReplaced = {"camera_model",
                                                  "intrinsics",
                                                  "distortion_model",
                                                  "distortion_coeffs",
                                                  "distortion_coefficients",
                                                  "resolution",
                                                  "calibration_rms_px",
                                                  "intrinsics_covariance"};
  std::string out;
  std::istringstream lines(sensor_text);
  bool skipping = false;
  for (std::string line; std::getline(lines, line);) {
    // An entry's continuation: indented, or a block sequence's "- " item.
    const bool continuation = !line.empty() && (line[0] == ' ' || line[0] == '-');
    if (!continuation) {
      const size_t colon = line.find(':');
      skipping = colon != std::string::npos && kReplaced.count(line.substr(0, colon)) > 0;
    }
    if (!skipping) out += line + "\n";
  }
  return out + CameraYaml(camera, "");
}

bool WriteFileAtomically(const fs::path& path, const std::string& text, std::string* error) {
  const fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  std::string tmpl = (dir / ("." + path.filename().string() + ".XXXXXX")).string();
  const int fd = mkstemp(tmpl.data());
  if (fd < 0) {
    *error = path.string() + ": cannot create a temporary file in " + dir.string() + ": " +
             std::strerror(errno);
    return false;
  }
  // A file rewritten keeps its permissions (mkstemp's are 0600).
  struct stat existing {};
  if (::stat(path.c_str(), &existing) == 0) ::fchmod(fd, existing.st_mode & 07777);
  size_t written = 0;
  while (written < text.size()) {
    const ssize_t n = ::write(fd, text.data() + written, text.size() - written);
    if (n < 0) break;
    written += static_cast<size_t>(n);
  }
  const bool ok = written == text.size() && ::fsync(fd) == 0;
  const int saved_errno = errno;
  ::close(fd);
  if (!ok || std::rename(tmpl.c_str(), path.c_str()) != 0) {
    *error = path.string() + ": cannot write: " + std::strerror(ok ? errno : saved_errno);
    std::remove(tmpl.c_str());
    return false;
  }
  return true;
}

bool SaveCamchain(const fs::path& path, const std::vector<NamedCamera>& cameras,
                  std::string* error) {
  return WriteFileAtomically(path, CamchainYaml(cameras), error);
}

bool LoadOpencvOmnidirYaml(const fs::path& path, Camera* camera, std::string* error) {
  try {
    const std::string file = path.string();
    std::string text = ReadText(path);
    // FileStorage's "%YAML:1.0" directive is not YAML 1.2: blank it out (keeping
    // line numbers).
    if (text.rfind("%YAML:", 0) == 0) text.replace(0, text.find('\n'), "");
    const YAML::Node root = ParseYaml(text, file);
    Reader reader(file);
    if (!root.IsMap()) reader.Fail(root, "(root)", "expected a map");
    int rows = 0, cols = 0;
    const std::vector<double> K = reader.OpencvMatrix(reader.Required(root, "camera_matrix", ""),
                                                      "camera_matrix", &rows, &cols);
    if (rows != 3 || cols != 3) {
      reader.Fail(root["camera_matrix"], "camera_matrix", "expected 3x3");
    }
    if (std::abs(K[1]) > 1e-9 * std::abs(K[0])) {
      reader.Fail(root["camera_matrix"], "camera_matrix",
                  "skew " + Format(K[1]) +
                      " is not supported (calibrate with CALIB_FIX_SKEW, the sample's -fs)");
    }
    const std::vector<double> D =
        reader.OpencvMatrix(reader.Required(root, "distortion_coefficients", ""),
                            "distortion_coefficients", &rows, &cols);
    if (D.size() != 4) {
      reader.Fail(root["distortion_coefficients"], "distortion_coefficients",
                  "expected 4 coefficients (k1, k2, p1, p2), got " + std::to_string(D.size()));
    }
    const YAML::Node xi_node = reader.Required(root, "xi", "");
    double xi = 0;
    if (xi_node.IsMap()) {  // a 1x1 !!opencv-matrix, as written from a cv::Mat
      const std::vector<double> m = reader.OpencvMatrix(xi_node, "xi", &rows, &cols);
      if (m.size() != 1) reader.Fail(xi_node, "xi", "expected one value");
      xi = m[0];
    } else {
      xi = reader.Number(xi_node, "xi");
    }
    UnifiedCamera<double>::Params params;
    params << xi, K[0], K[4], K[2], K[5], D[0], D[1], D[2], D[3];
    Camera result;
    result.model = UnifiedCamera<double>(params);
    std::string why;
    if (!ParamsValid(result.model, &why)) reader.Fail(root, "camera_matrix, xi", why);
    if (root["image_width"] && root["image_height"]) {
      result.width = reader.Integer(root["image_width"], "image_width");
      result.height = reader.Integer(root["image_height"], "image_height");
    }
    *camera = result;
    return true;
  } catch (const FileError& e) {
    *error = e.what();
    return false;
  }
}

}  // namespace corral

// `corral detect`: tags, collars and the goal marker in images of one camera,
// as JSON lines (docs/design.md, Formats) and overlays; `--learn-colour` measures
// an HSV range for the team file.
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "corral/apps/commands.h"
#include "corral/datasets/dataset.h"
#include "corral/perception/apriltag_library.h"
#include "corral/perception/camchain.h"
#include "corral/perception/mount.h"
#include "corral/perception/tag_detector.h"
#include "corral/pipeline/eyes.h"
#include "corral/viz/output_path.h"
#include "json_writer.h"
#include "tag_flags.h"

namespace corral {
namespace {

// Pixels to 1e-4 px and bearings to 1e-9, finer than any detector.
void Vector2(JsonWriter& j, const Eigen::Vector2d& v) {
  j.BeginArray().Number(v.x(), 9).Number(v.y(), 9).EndArray();
}
void Vector3(JsonWriter& j, const Eigen::Vector3d& v) {
  j.BeginArray().Number(v.x(), 10).Number(v.y(), 10).Number(v.z(), 10).EndArray();
}

std::string FrameJson(const std::string& image, const FrameDetections& frame) {
  JsonWriter j;
  j.BeginObject().Key("image").String(image).Key("tags").BeginArray();
  for (const Detection& d : frame.detections) {
    if (d.kind != Detection::Kind::kTag) continue;
    j.BeginObject().Key("family").String(d.family).Key("id").Int(d.target);
    j.Key("corners_px").BeginArray();
    for (const auto& p : d.pixels) Vector2(j, p);
    j.EndArray().Key("bearings").BeginArray();
    for (const auto& b : d.bearings) Vector3(j, b);
    j.EndArray().Key("decision_margin").Number(d.quality).EndObject();
  }
  j.EndArray().Key("collars").BeginArray();
  for (const Detection& d : frame.detections) {
    if (d.kind != Detection::Kind::kCollar) continue;
    j.BeginObject().Key("robot").Int(d.target).Key("center_px");
    Vector2(j, d.pixels[0]);
    j.Key("bearing");
    Vector3(j, d.bearings[0]);
    j.Key("range").Number(d.range.value_or(NAN));
    j.Key("range_sigma").Number(d.range_sigma.value_or(NAN)).EndObject();
  }
  j.EndArray();
  for (const Detection& d : frame.detections) {
    if (d.kind != Detection::Kind::kGoal) continue;
    j.Key("goal").BeginObject().Key("center_px");
    Vector2(j, d.pixels[0]);
    j.Key("bearing");
    Vector3(j, d.bearings[0]);
    j.Key("range").Number(d.range.value_or(NAN)).EndObject();
  }
  j.EndObject();
  return j.str();
}

std::string FrameLine(const std::string& image, const FrameDetections& frame) {
  std::string tags, collars, goal;
  int n_tags = 0, n_collars = 0;
  char buf[64];
  for (const Detection& d : frame.detections) {
    switch (d.kind) {
      case Detection::Kind::kTag:
        tags += (n_tags++ ? ", " : "") + std::to_string(d.target);
        break;
      case Detection::Kind::kCollar:
        std::snprintf(buf, sizeof(buf), "%srobot %d at %.2f m", n_collars++ ? ", " : "", d.target,
                      d.range.value_or(NAN));
        collars += buf;
        break;
      case Detection::Kind::kGoal:
        std::snprintf(buf, sizeof(buf), ", the goal at %.2f m", d.range.value_or(NAN));
        goal = buf;
        break;
    }
  }
  std::string line = image + ": " + std::to_string(n_tags) + " tag(s)";
  if (n_tags) line += " (" + tags + ")";
  line += ", " + std::to_string(n_collars) + " collar(s)";
  if (n_collars) line += " (" + collars + ")";
  return line + goal;
}

// --family NAME[:BORDER]: an AprilTag family (tag36h11, tag25h9, tag16h5 or
// Kalibr's t36h11, t25h9, t16h5) and the width of its tags' black border in
// bits, 1 (the AprilTag layout, the default) or 2 (Kalibr's printed grids,
// searched with AprilTagLibrary::Options::part_squares).
bool ParseFamily(const std::string& spec, std::string* family, int* border_bits,
                 std::string* error) {
  const size_t colon = spec.find(':');
  std::string name = spec.substr(0, colon);
  *border_bits = 1;
  if (colon != std::string::npos) {
    const std::string border = spec.substr(colon + 1);
    if (border != "1" && border != "2") {
      *error = "'" + spec + "': unsupported border '" + border +
               "' (1: the AprilTag layout, 2: Kalibr's, e.g. tag36h11:2)";
      return false;
    }
    *border_bits = border[0] - '0';
  }
  if (!AprilTagLibrary::FamilySupported(name)) {
    *error = "'" + spec + "': unsupported family '" + name +
             "' (tag36h11, tag25h9, tag16h5 or Kalibr's t36h11, t25h9, t16h5, optionally "
             "followed by :1 or :2, the black border's width in bits)";
    return false;
  }
  if (name.rfind("tag", 0) != 0) name = "tag" + name.substr(1);  // Kalibr's spelling
  *family = name;
  return true;
}

// "X,Y,W,H" in pixels.
std::optional<cv::Rect> ParseRect(const std::string& s) {
  int x = 0, y = 0, w = 0, h = 0;
  char tail = 0;
  if (std::sscanf(s.c_str(), "%d,%d,%d,%d%c", &x, &y, &w, &h, &tail) != 4) return std::nullopt;
  if (w <= 0 || h <= 0) return std::nullopt;
  return cv::Rect(x, y, w, h);
}

int LearnColourFromImage(const DetectCommand& command, std::ostream& out, std::ostream& err) {
  const std::optional<cv::Rect> region = ParseRect(*command.learn_colour);
  if (!region) {
    err << "--learn-colour: '" << *command.learn_colour
        << "' is not X,Y,W,H (pixels, width and height positive)\n";
    return kExitRefused;
  }
  if (command.images.size() != 1) {
    err << "--learn-colour: takes exactly one image, got " << command.images.size() << "\n";
    return kExitRefused;
  }
  const std::string path = command.images[0].string();
  const cv::Mat image = cv::imread(path, cv::IMREAD_COLOR);
  if (image.empty()) {
    err << path << ": cannot be read as an image\n";
    return kExitRefused;
  }
  std::string error;
  const std::optional<HsvBounds> hsv = LearnColour(image, *region, {}, &error);
  if (!hsv) {
    err << path << ": --learn-colour " << *command.learn_colour << ": " << error << "\n";
    return kExitFailure;
  }
  if (command.json) {
    JsonWriter j;
    j.BeginObject().Key("image").String(path).Key("hsv").BeginObject();
    j.Key("h").BeginArray().Number(hsv->h_min).Number(hsv->h_max).EndArray();
    j.Key("s").BeginArray().Number(hsv->s_min).Number(hsv->s_max).EndArray();
    j.Key("v").BeginArray().Number(hsv->v_min).Number(hsv->v_max).EndArray();
    out << j.EndObject().EndObject().str() << "\n";
    return kExitOk;
  }
  char line[200];
  std::snprintf(line, sizeof(line),
                "hsv: {h: [%.1f, %.1f], s: [%.3f, %.3f], v: [%.3f, %.3f]}  # the collar's range "
                "for team.yaml",
                hsv->h_min, hsv->h_max, hsv->s_min, hsv->s_max, hsv->v_min, hsv->v_max);
  out << line << "\n";
  return kExitOk;
}

// The --team file with --robot in it; false with the reason on err.
bool LoadDetectTeam(const DetectCommand& command, std::optional<Team>* team, std::ostream& err) {
  std::vector<TeamDocument> docs = LoadTeams(*command.team);
  if (docs.empty() || !docs[0].team) {
    err << (docs.empty() ? command.team->string() + ": no team document" : docs[0].error->Message())
        << "\n";
    return false;
  }
  *team = *std::move(docs[0].team);
  if (command.robot >= 0 && !(*team)->Robot(command.robot)) {
    err << command.team->string() << ": --robot " << command.robot
        << ": no robot with this id in the team\n";
    return false;
  }
  return true;
}

// The mount: the sensor.yaml's T_BS, else the team file's camera of
// --robot, else none known. The tag views follow it (RingsForMount: a
// camera that looks down at a known height is searched where the object's
// tags can be, any other over its whole field of view); collar ranges
// assume the renderer's default mount when none is known. False (the reason
// on err) for a T_BS that is there but unusable: it is refused, not taken
// for none.
bool FindMount(const DetectCommand& command, const std::optional<Team>& team,
               std::optional<Eigen::Isometry3d>* known_mount, std::ostream& err) {
  std::vector<DatasetProblem> problems;
  if (const std::optional<CameraSensor> sensor = LoadSensor(command.camera, &problems)) {
    *known_mount = sensor->RobotFromCamera();
  } else if (const auto bad_mount = std::find_if(problems.begin(), problems.end(),
                                                 [](const DatasetProblem& p) {
                                                   return p.message.rfind("T_BS", 0) == 0 &&
                                                          p.message.find("missing") ==
                                                              std::string::npos;
                                                 });
             bad_mount != problems.end()) {
    err << bad_mount->Message() << "\n";
    return false;
  } else if (team && command.robot >= 0) {
    const RobotLook* look = team->Robot(command.robot);
    *known_mount = DownLookingMount(look->camera_height, look->camera_yaw);
  } else if (team) {
    err << "note: " << command.camera.string()
        << " has no T_BS; collar ranges assume a down-looking camera 0.45 m up\n";
  }
  return true;
}

// The detections of every image through `eyes`: a line (JSON line) each on
// out, an overlay per image into --draw. kExitRefused when an image was
// unreadable or refused (the others are still answered), kExitFailure when
// an overlay could not be written.
int DetectImages(const DetectCommand& command, bool colour_images, Eyes& eyes, std::ostream& out,
                 std::ostream& err) {
  int refused = 0;
  std::string error;
  for (const std::filesystem::path& path : command.images) {
    // Tags alone are found in the decoder's own grey image, as the AprilTag
    // library's reference reads its test photos: a JPEG decoded to colour
    // and converted to grey rounds its levels differently, enough to move a
    // real photo's corners by tenths of a pixel. Collars need the colour.
    const cv::Mat image =
        cv::imread(path.string(), colour_images ? cv::IMREAD_COLOR : cv::IMREAD_GRAYSCALE);
    FrameDetections frame;
    std::string collar_note;
    if (image.empty()) {
      error = "cannot be read as an image";
    } else if (!eyes.See(image, Nanoseconds(0), &frame, &error, &collar_note)) {
      error = "refused: " + error;
    } else {
      error.clear();
      if (!collar_note.empty()) err << path.string() << ": no collars: " << collar_note << "\n";
    }
    if (!error.empty()) {
      err << path.string() << ": " << error << "\n";
      if (command.json) {
        JsonWriter j;
        j.BeginObject().Key("image").String(path.string()).Key("error").String(error).EndObject();
        out << j.str() << "\n";
      }
      ++refused;
      continue;
    }
    out << (command.json ? FrameJson(path.string(), frame) : FrameLine(path.string(), frame))
        << "\n";
    if (command.draw) {
      const std::filesystem::path png = *command.draw / (path.stem().string() + ".png");
      cv::Mat colour = image;
      if (image.channels() == 1) cv::cvtColor(image, colour, cv::COLOR_GRAY2BGR);
      if (!cv::imwrite(png.string(), DrawDetections(colour, frame))) {
        err << png.string() << ": cannot be written\n";
        return kExitFailure;
      }
    }
  }
  return refused ? kExitRefused : kExitOk;
}

}  // namespace

int RunDetect(const DetectCommand& command, std::ostream& out, std::ostream& err) {
  if (command.learn_colour) return LearnColourFromImage(command, out, err);
  if (!CheckOverlayNames(command.draw, command.images, "--draw", err)) return kExitRefused;
  std::string error;
  std::vector<NamedCamera> cameras;
  if (!LoadCamchain(command.camera, &cameras, &error)) {
    err << error << "\n";
    return kExitRefused;
  }
  const Camera& camera = cameras.front().camera;
  std::optional<Team> team;
  if (command.team && !LoadDetectTeam(command, &team, err)) return kExitRefused;
  std::optional<Eigen::Isometry3d> known_mount;
  if (!FindMount(command, team, &known_mount, err)) return kExitRefused;
  const Eigen::Isometry3d mount = known_mount.value_or(DownLookingMount(0.45, 0.0));
  EyesOptions options;
  if (!ParseFamily(command.family, &options.tags.family, &options.tags.library.border_bits,
                   &error)) {
    err << "--family: " << error << "\n";
    return kExitRefused;
  }
  // Kalibr's two-bit tags come on its aprilgrid, with its gap squares.
  options.tags.library.part_squares = options.tags.library.border_bits == 2;
  if (!ParamsValid(camera.model, &error)) {
    err << command.camera.string() << ": " << error << "\n";
    return kExitRefused;
  }
  options.tags.rings = RingsForMount(camera, known_mount);
  options.views_from_mount = false;  // the mount may be unknown here
  ApplyTagFlags(command.tags, &options.tags);
  std::optional<Eyes> eyes =
      Eyes::Create(camera, mount, team ? &*team : nullptr, command.robot, options, &error);
  if (!eyes) {
    err << command.camera.string() << ": " << error << "\n";
    return kExitRefused;
  }
  if (command.draw) {
    std::error_code ec;
    std::filesystem::create_directories(*command.draw, ec);
    if (ec) {
      err << command.draw->string() << ": cannot be created: " << ec.message() << "\n";
      return kExitFailure;
    }
  }
  return DetectImages(command, team.has_value(), *eyes, out, err);
}

}  // namespace corral

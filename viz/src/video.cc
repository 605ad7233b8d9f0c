// MP4 through the ffmpeg executable.
#include "corral/viz/video.h"

#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <sstream>

#include "figure.h"

namespace corral {
namespace {

// The `ffmpeg` executable on PATH, or empty.
std::string FindFfmpeg() {
  const char* env = std::getenv("PATH");
  std::stringstream dirs(env ? env : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    const std::string candidate = (dir.empty() ? "." : dir) + "/ffmpeg";
    if (::access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return "";
}

constexpr const char* kNoFfmpeg =
    "the ffmpeg executable is not on PATH: install it (sudo apt-get install ffmpeg)";

std::string ShellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace

bool VideoWriter::Available(std::string* error) {
  if (!FindFfmpeg().empty()) return true;
  *error = kNoFfmpeg;
  return false;
}

std::optional<VideoWriter> VideoWriter::Open(const std::filesystem::path& path, int width,
                                             int height, int fps, PixelFormat format,
                                             std::string* error) {
  const auto fail = [&](const std::string& why) {
    *error = path.string() + ": " + why;
    return std::nullopt;
  };
  std::string ext = path.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".mp4") return fail("the video must end in .mp4");
  if (width < 2 || height < 2 || width % 2 || height % 2 || fps < 1) {
    return fail("bad video size or rate (even width and height, fps >= 1)");
  }
  const std::string ffmpeg = FindFfmpeg();
  if (ffmpeg.empty()) {
    return fail(kNoFfmpeg);
  }
  const std::filesystem::path tmp = viz::TempBeside(path);
  const std::string command =
      ShellQuote(ffmpeg) + " -y -loglevel error -f rawvideo -pix_fmt " +
      (format == PixelFormat::kRgb24 ? "rgb24" : "bgr24") + " -s " + std::to_string(width) + "x" +
      std::to_string(height) + " -r " + std::to_string(fps) +
      " -i - -c:v libx264 -pix_fmt yuv420p -movflags +faststart -f mp4 " + ShellQuote(tmp.string());
  // A dying ffmpeg must fail the write, not kill this process.
  std::signal(SIGPIPE, SIG_IGN);
  FILE* pipe = ::popen(command.c_str(), "w");
  if (!pipe) return fail("cannot start ffmpeg");
  return VideoWriter(path, tmp, pipe, static_cast<size_t>(width) * height * 3);
}

VideoWriter::VideoWriter(std::filesystem::path path, std::filesystem::path tmp, FILE* pipe,
                         size_t bytes)
    : path_(std::move(path)), tmp_(std::move(tmp)), pipe_(pipe), frame_bytes_(bytes) {}

VideoWriter::VideoWriter(VideoWriter&& other) noexcept
    : path_(std::move(other.path_)),
      tmp_(std::move(other.tmp_)),
      pipe_(other.pipe_),
      frame_bytes_(other.frame_bytes_),
      ok_(other.ok_) {
  other.pipe_ = nullptr;
  other.tmp_.clear();
}

VideoWriter::~VideoWriter() {
  Close();
  std::error_code ec;
  if (!tmp_.empty()) std::filesystem::remove(tmp_, ec);
}

void VideoWriter::Close() {
  if (!pipe_) return;
  ok_ = ::pclose(pipe_) == 0 && ok_;
  pipe_ = nullptr;
}

bool VideoWriter::Write(const unsigned char* pixels) {
  if (!pipe_ || !ok_) return false;
  ok_ = std::fwrite(pixels, 1, frame_bytes_, pipe_) == frame_bytes_;
  return ok_;
}

bool VideoWriter::Finish(std::string* error) {
  Close();
  if (!ok_) {
    *error = path_.string() + ": ffmpeg failed";
    return false;
  }
  const bool committed = viz::Commit(tmp_, path_, error);
  tmp_.clear();
  return committed;
}

}  // namespace corral

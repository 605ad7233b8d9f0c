// An MP4 written frame by frame through the `ffmpeg` executable (libx264,
// yuv420p) into a temporary file beside the target, renamed into place only
// when ffmpeg succeeds: an interrupted or failed write leaves no video.
// Open ignores SIGPIPE for the process, so a dying ffmpeg fails Write
// instead of killing the caller.
#pragma once

#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>

namespace corral {

class VideoWriter {
 public:
  // width and height even (H.264); frames are rgb24 or bgr24 rows, packed.
  enum class PixelFormat { kRgb24, kBgr24 };
  // Nothing, with the reason naming `path`, when the extension is not .mp4,
  // the size is odd or ffmpeg is not on PATH or does not start.
  static std::optional<VideoWriter> Open(const std::filesystem::path& path, int width, int height,
                                         int fps, PixelFormat format, std::string* error);
  // True when the ffmpeg executable is on PATH; else false with the reason.
  static bool Available(std::string* error);
  VideoWriter(VideoWriter&& other) noexcept;
  VideoWriter& operator=(VideoWriter&&) = delete;
  ~VideoWriter();  // without Finish: the temporary file is removed

  // One frame of width * height * 3 bytes. False once ffmpeg has died.
  bool Write(const unsigned char* pixels);
  // Closes ffmpeg and renames the file into place; false with the reason.
  bool Finish(std::string* error);

 private:
  VideoWriter(std::filesystem::path path, std::filesystem::path tmp, FILE* pipe, size_t bytes);
  void Close();
  std::filesystem::path path_, tmp_;
  FILE* pipe_ = nullptr;
  size_t frame_bytes_ = 0;
  bool ok_ = true;
};

}  // namespace corral

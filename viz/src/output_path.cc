// Output paths checked up front.
#include "corral/viz/output_path.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <map>
#include <string>

#include "corral/viz/video.h"

namespace corral {

bool CheckOutputPath(const std::optional<std::filesystem::path>& path, const char* option,
                     std::initializer_list<const char*> extensions, std::ostream& err) {
  namespace fs = std::filesystem;
  if (!path) return true;
  const auto fail = [&](const std::string& why) {
    err << "error: " << option << ": " << path->string() << ": " << why << "\n";
    return false;
  };
  std::string extension = path->extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (std::none_of(extensions.begin(), extensions.end(),
                   [&](const char* e) { return extension == e; })) {
    std::string formats;
    for (const char* e : extensions) formats += (formats.empty() ? "" : " or ") + std::string(e);
    return fail("writes " + formats + " only, not '" + path->extension().string() + "'");
  }
  std::error_code ec;
  if (fs::is_directory(*path, ec)) return fail("is a folder");
  const fs::path folder = path->parent_path().empty() ? fs::path(".") : path->parent_path();
  if (!fs::is_directory(folder, ec)) return fail("cannot write: no folder " + folder.string());
  if (::access(folder.c_str(), W_OK) != 0) {
    return fail("cannot write: folder " + folder.string() + " is not writable");
  }
  return true;
}

bool CheckVideoPath(const std::optional<std::filesystem::path>& path, const char* option,
                    std::ostream& err) {
  if (!CheckOutputPath(path, option, {".mp4"}, err)) return false;
  std::string why;
  if (path && !VideoWriter::Available(&why)) {
    err << "error: " << option << ": " << path->string() << ": " << why << "\n";
    return false;
  }
  return true;
}

bool MakeOutputFolder(const std::filesystem::path& folder, const char* option, std::ostream& err) {
  namespace fs = std::filesystem;
  const auto fail = [&](const std::string& why) {
    err << "error: " << option << ": " << folder.string() << ": " << why << "\n";
    return false;
  };
  std::error_code ec;
  const fs::file_status status = fs::status(folder, ec);
  if (status.type() == fs::file_type::not_found) {
    if (!fs::create_directories(folder, ec) || ec) return fail("cannot create: " + ec.message());
  } else if (ec) {
    return fail("cannot be resolved: " + ec.message());
  } else if (status.type() != fs::file_type::directory) {
    return fail("is a file, not a folder");
  }
  if (::access(folder.c_str(), W_OK | X_OK) != 0) return fail("the folder is not writable");
  return true;
}

bool CheckOverlayNames(const std::optional<std::filesystem::path>& folder,
                       const std::vector<std::filesystem::path>& inputs, const char* option,
                       std::ostream& err) {
  if (!folder) return true;
  std::map<std::string, const std::filesystem::path*> first_of;
  for (const std::filesystem::path& input : inputs) {
    const auto [it, inserted] = first_of.emplace(input.stem().string(), &input);
    if (!inserted) {
      err << "error: " << option << ": " << it->second->string() << " and " << input.string()
          << " would both be drawn to " << (*folder / (it->first + ".png")).string()
          << " (overlays are named by the image's file stem)\n";
      return false;
    }
  }
  return true;
}

}  // namespace corral

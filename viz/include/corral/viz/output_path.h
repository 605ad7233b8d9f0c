// Output paths of pictures checked before the work that fills them: the
// extension names a format the writer makes, and the folder can take the file.
#pragma once

#include <filesystem>
#include <initializer_list>
#include <optional>
#include <ostream>
#include <vector>

namespace corral {

// True when `path` is absent, or ends in one of `extensions` (lower case,
// with the dot; matched in any case) and names no folder, inside an existing
// folder this process may write. Otherwise false, with "error: OPTION: PATH:
// REASON" on `err`.
bool CheckOutputPath(const std::optional<std::filesystem::path>& path, const char* option,
                     std::initializer_list<const char*> extensions, std::ostream& err);

// CheckOutputPath for an MP4 video (.mp4), and the ffmpeg executable that
// writes it on PATH.
bool CheckVideoPath(const std::optional<std::filesystem::path>& path, const char* option,
                    std::ostream& err);

// Makes `folder` (with its parents, as render and detect --draw do) for
// files written into it, overwriting any of the same names. False, with
// "error: OPTION: FOLDER: REASON" on `err`, when it names a file, cannot be
// made, or is a folder this process may not write; then nothing is made.
bool MakeOutputFolder(const std::filesystem::path& folder, const char* option, std::ostream& err);

// True when `folder` is absent, or the overlays FOLDER/STEM.png of `inputs`
// are distinct files (no two inputs share a file stem, which would overwrite
// one overlay with the other). Otherwise false, naming both inputs on `err`
// as "error: OPTION: ...".
bool CheckOverlayNames(const std::optional<std::filesystem::path>& folder,
                       const std::vector<std::filesystem::path>& inputs, const char* option,
                       std::ostream& err);

}  // namespace corral

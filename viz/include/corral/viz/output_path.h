// Output paths of pictures checked before the work that fills them: the
// extension names a format the writer makes, and the folder can take the file.
#pragma once

#include <filesystem>
#include <initializer_list>
#include <optional>
#include <ostream>

namespace corral {

// True when `path` is absent, or ends in one of `extensions` (lower case,
// with the dot; matched in any case) and names no folder, inside an existing
// folder this process may write. Otherwise false, with "error: OPTION: PATH:
// REASON" on `err`.
bool CheckOutputPath(const std::optional<std::filesystem::path>& path, const char* option,
                     std::initializer_list<const char*> extensions, std::ostream& err);

}  // namespace corral

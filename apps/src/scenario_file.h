// Private to corral_apps: the one scenario document a command takes.
#pragma once

#include <filesystem>
#include <optional>
#include <ostream>

#include "corral/scene/scenario.h"

namespace corral {

// The one scenario document of `file`, its warnings and errors on err;
// nothing when the file does not hold exactly one valid document
// (`command` names the command in the message).
inline std::optional<Scenario> LoadOneScenario(const std::filesystem::path& file,
                                               const char* command, std::ostream& err) {
  const std::vector<ScenarioDocument> docs = LoadScenarios(file);
  for (const ScenarioDocument& d : docs) {
    for (const SceneError& w : d.warnings) err << "warning: " << w.Message() << "\n";
    if (d.error) err << d.error->Message() << "\n";
  }
  if (docs.size() != 1 || !docs[0].scenario) {
    if (docs.size() > 1)
      err << file.string() << ": " << command << " takes one scenario document\n";
    return std::nullopt;
  }
  return *docs[0].scenario;
}

}  // namespace corral

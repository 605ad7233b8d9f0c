// Private to corral_apps: the tag detector's flags of detect, replay and
// node, defined once on the command line and turned into the detector's
// options once.
#pragma once

#include <CLI/CLI.hpp>

#include "corral/apps/commands.h"
#include "corral/perception/tag_detector.h"

namespace corral {

// Adds --tag-decimate, --tag-keep-lost, --tag-threads and --tag-contrast
// bound to `flags` (their defaults shown from it). The tracking switch is
// each command's own (detect's --tracking, replay's --no-tracking).
void AddTagFlags(CLI::App* app, TagFlags* flags);

// Writes `flags` into `options`: the library's quad_decimate (with edges
// refined back to full resolution when decimated), tracking, keep_lost when
// given, view threads and contrast.
void ApplyTagFlags(const TagFlags& flags, TagDetector::Options* options);

}  // namespace corral

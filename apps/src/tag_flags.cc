// The tag detector's command-line flags.
#include "tag_flags.h"

namespace corral {

void AddTagFlags(CLI::App* app, TagFlags* flags) {
  app->add_option("--tag-decimate", flags->decimate,
                  "Find tag outlines at 1/N resolution or coarser (corners still refined at "
                  "full); 1: each view's own, 1.5..2 at 1024x768, full at 640x480; 2 is "
                  "faster at 640x480 and loses far tags")
      ->check(CLI::Range(1, 4))
      ->capture_default_str();
  app->add_option("--tag-keep-lost", flags->keep_lost,
                  "A tracked tag not found again stays tracked this many frames before it is "
                  "dropped and the frame searched whole (default: the detector's) [frames]")
      ->check(CLI::Range(0, 10));
  app->add_option(
         "--tag-threads", flags->threads,
         "Threads that search the tag views, each view on one (the tags do not depend on it)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  app->add_option("--tag-contrast", flags->contrast,
                  "Look for tag outlines only where the grey levels around span at least this "
                  "fraction of the frame's spread (1st to 99th percentile); 0: 5 grey levels "
                  "everywhere, the AprilTag library's own (slower, for a tag in deep shadow)")
      ->check(CLI::Range(0.0, 0.99))
      ->capture_default_str();
}

void ApplyTagFlags(const TagFlags& flags, TagDetector::Options* options) {
  options->library.quad_decimate = static_cast<float>(flags.decimate);
  options->library.refine_edges = flags.decimate > 1;
  options->tracking.enabled = flags.tracking;
  if (flags.keep_lost) options->tracking.keep_lost = *flags.keep_lost;
  options->view_threads = flags.threads;
  options->relative_white_black_diff = flags.contrast;
}

}  // namespace corral

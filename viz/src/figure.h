// Shared by the figures: colours, owners of cairo objects, and writing a
// PNG or SVG atomically (a temporary file beside the target, then renamed).
#pragma once

#include <cairo.h>

#include <filesystem>
#include <functional>
#include <memory>
#include <string>

namespace corral::viz {

struct Rgb {
  double r, g, b;
};
constexpr Rgb kInk{0.13, 0.13, 0.15};
constexpr Rgb kGrid{0.88, 0.89, 0.91};
constexpr Rgb kMuted{0.42, 0.43, 0.47};
constexpr Rgb kCObj{0.22, 0.42, 0.69};     // C_OBJ_i
constexpr Rgb kClosure{0.98, 0.75, 0.15};  // C_cls

inline void SetColour(cairo_t* cr, const Rgb& c, double alpha = 1.0) {
  cairo_set_source_rgba(cr, c.r, c.g, c.b, alpha);
}

struct SurfaceDeleter {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextDeleter {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
};
using Surface = std::unique_ptr<cairo_surface_t, SurfaceDeleter>;
using Context = std::unique_ptr<cairo_t, ContextDeleter>;

// A hidden file beside path, named for this process, with path's extension.
std::filesystem::path TempBeside(const std::filesystem::path& path);

// Renames tmp to path; on failure removes tmp and says why in *error.
bool Commit(const std::filesystem::path& tmp, const std::filesystem::path& path,
            std::string* error);

// Draws a width x height [px] figure with `draw` into path, PNG or SVG by its
// extension (precondition: one of the two), never leaving a partial file.
bool WriteFigure(const std::filesystem::path& path, double width, double height,
                 const std::function<void(cairo_t*)>& draw, std::string* error);

}  // namespace corral::viz

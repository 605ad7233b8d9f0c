// Atomic PNG and SVG output for the figures.
#include "figure.h"

#include <cairo-svg.h>
#include <unistd.h>

#include <cmath>

namespace corral::viz {

std::filesystem::path TempBeside(const std::filesystem::path& path) {
  const std::filesystem::path dir = path.parent_path();
  std::string name = ".";
  name += path.stem().string();
  name += ".tmp";
  name += std::to_string(::getpid());
  name += path.extension().string();
  return (dir.empty() ? std::filesystem::path(".") : dir) / name;
}

bool Commit(const std::filesystem::path& tmp, const std::filesystem::path& path,
            std::string* error) {
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (!ec) return true;
  std::filesystem::remove(tmp, ec);
  if (error) *error = path.string() + ": cannot write: " + ec.message();
  return false;
}

bool WriteFigure(const std::filesystem::path& path, double width, double height,
                 const std::function<void(cairo_t*)>& draw, std::string* error) {
  const bool svg = path.extension() == ".svg" || path.extension() == ".SVG";
  const std::filesystem::path tmp = TempBeside(path);
  cairo_status_t status;
  {
    Surface surface(svg ? cairo_svg_surface_create(tmp.c_str(), width, height)
                        : cairo_image_surface_create(CAIRO_FORMAT_RGB24,
                                                     static_cast<int>(std::ceil(width)),
                                                     static_cast<int>(std::ceil(height))));
    Context cr(cairo_create(surface.get()));
    draw(cr.get());
    status = cairo_status(cr.get());
    if (status == CAIRO_STATUS_SUCCESS && !svg) {
      status = cairo_surface_write_to_png(surface.get(), tmp.c_str());
    }
    cairo_surface_finish(surface.get());
    if (status == CAIRO_STATUS_SUCCESS) status = cairo_surface_status(surface.get());
  }
  if (status != CAIRO_STATUS_SUCCESS) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    if (error) *error = path.string() + ": cannot write: " + cairo_status_to_string(status);
    return false;
  }
  return Commit(tmp, path, error);
}

}  // namespace corral::viz

# Finds cairo through pkg-config (Debian ships no CMake config for it) and
# defines the imported target Cairo::Cairo.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(PC_CAIRO QUIET IMPORTED_TARGET cairo)
endif()
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(Cairo REQUIRED_VARS PC_CAIRO_FOUND VERSION_VAR PC_CAIRO_VERSION)
if(Cairo_FOUND AND NOT TARGET Cairo::Cairo)
  add_library(Cairo::Cairo ALIAS PkgConfig::PC_CAIRO)
endif()

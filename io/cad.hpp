// B-spline surfaces for CAD systems through OpenCASCADE (Debian libocct-data-exchange-dev): STEP
// (AP214, a face on a B_SPLINE_SURFACE_WITH_KNOTS) and IGES (entity 128). Optional at build time:
// without OpenCASCADE every call throws UsageError saying how to enable it.
#pragma once

#include <lsproj/bspline.hpp>

#include <string>

namespace lsproj::io {

// Whether this build writes STEP and IGES; require_cad throws UsageError, saying how to enable
// them, where it does not.
bool cad_available();
void require_cad();

// x rounded to 10 significant digits: what OpenCASCADE's STEP writer keeps of every number (it
// writes 12 decimals below 0.1 and from 1000 on, and at most 15 characters between), so that a
// surface rounded by it is written to STEP exactly and its JSON holds the same numbers. IGES keeps
// 9 decimals between 0.1 and 1 (one digit fewer there).
double round_for_cad(double x);
BSplineSurface round_for_cad(BSplineSurface s);

// The whole file's text; `name` goes into its header (the file's name). The header's time stamp is
// SOURCE_DATE_EPOCH's where that is set (reproducible files), else the time of writing.
std::string step_text(const BSplineSurface& s, const std::string& name);
std::string iges_text(const BSplineSurface& s, const std::string& name);

// The first B-spline surface of a STEP or IGES file, read back by OpenCASCADE (InputError when the
// file has none).
BSplineSurface read_cad_surface(const std::string& path);

}  // namespace lsproj::io

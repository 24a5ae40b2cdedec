// lsproj: least-squares projection of points onto raw point clouds, and the operations built on it.
//
//   lsproj::PointFile scan = lsproj::read("scan.ply");
//   lsproj::thin(scan.cloud);               // defaults resolved from the cloud
//   lsproj::write("thinned.ply", scan);     // same header and attributes
#pragma once

#include <lsproj/bspline.hpp>
#include <lsproj/cloud.hpp>
#include <lsproj/errors.hpp>
#include <lsproj/io.hpp>
#include <lsproj/jobs.hpp>
#include <lsproj/operations.hpp>
#include <lsproj/params.hpp>
#include <lsproj/projection.hpp>
#include <lsproj/version.hpp>

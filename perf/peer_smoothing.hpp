// The peers' smoothing of a whole cloud, as a user of CGAL or PCL would call it, timed without
// the conversions: CGAL's jet_smooth_point_set and bilateral_smooth_point_set, and PCL's
// MovingLeastSquares (order 2, every point projected, no upsampling, all threads). Shared by
// perf/peers and perf/thinning_quality.
#pragma once

#include <lsproj/cloud.hpp>

#include <tbb/info.h>

#include <chrono>
#include <vector>

#if LSPROJ_HAVE_CGAL
#include <CGAL/Simple_cartesian.h>
#include <CGAL/bilateral_smooth_point_set.h>
#include <CGAL/jet_estimate_normals.h>
#include <CGAL/jet_smooth_point_set.h>
#include <CGAL/mst_orient_normals.h>
#include <CGAL/property_map.h>

#include <utility>
#endif

#if LSPROJ_HAVE_PCL
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/mls.h>
#endif

namespace lsproj::perf {

struct Smoothed {
  std::vector<Vec3> points;
  double seconds = 0.0;
};

#if LSPROJ_HAVE_CGAL
inline Smoothed cgal_jet_smooth(const Cloud& cloud, unsigned k) {
  using Point = CGAL::Simple_cartesian<double>::Point_3;
  std::vector<Point> pts;
  pts.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) pts.emplace_back(cloud.x[i], cloud.y[i], cloud.z[i]);
  const auto t0 = std::chrono::steady_clock::now();
  CGAL::jet_smooth_point_set<CGAL::Parallel_if_available_tag>(pts, k);
  Smoothed out{{}, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()};
  out.points.reserve(pts.size());
  for (const auto& p : pts) out.points.emplace_back(p.x(), p.y(), p.z());
  return out;
}

// CGAL's bilateral smoothing as its documentation runs it: normals by jet fitting over k
// neighbours, oriented over their MST, then `passes` passes of bilateral_smooth_point_set over k
// neighbours with a sharpness angle of 25 degrees; the normals' estimate is timed with it.
inline Smoothed cgal_bilateral_smooth(const Cloud& cloud, unsigned k, unsigned passes) {
  using Kernel = CGAL::Simple_cartesian<double>;
  using PointNormal = std::pair<Kernel::Point_3, Kernel::Vector_3>;
  std::vector<PointNormal> pts;
  pts.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i)
    pts.emplace_back(Kernel::Point_3(cloud.x[i], cloud.y[i], cloud.z[i]), Kernel::Vector_3(0, 0, 0));
  const auto maps = CGAL::parameters::point_map(CGAL::First_of_pair_property_map<PointNormal>())
                        .normal_map(CGAL::Second_of_pair_property_map<PointNormal>());
  const auto t0 = std::chrono::steady_clock::now();
  CGAL::jet_estimate_normals<CGAL::Parallel_if_available_tag>(pts, k, maps);
  CGAL::mst_orient_normals(pts, k, maps);
  for (unsigned p = 0; p < passes; ++p)
    CGAL::bilateral_smooth_point_set<CGAL::Parallel_if_available_tag>(pts, k, maps.sharpness_angle(25.0));
  Smoothed out{{}, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()};
  out.points.reserve(pts.size());
  for (const auto& p : pts) out.points.emplace_back(p.first.x(), p.first.y(), p.first.z());
  return out;
}
#endif

#if LSPROJ_HAVE_PCL
// PCL stores float coordinates: at 1000 mm that is 6e-5 mm, far below the noise.
inline Smoothed pcl_mls_smooth(const Cloud& cloud, double radius) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr in(new pcl::PointCloud<pcl::PointXYZ>);
  for (std::size_t i = 0; i < cloud.size(); ++i)
    in->push_back(pcl::PointXYZ(static_cast<float>(cloud.x[i]), static_cast<float>(cloud.y[i]),
                                static_cast<float>(cloud.z[i])));
  pcl::PointCloud<pcl::PointXYZ> smoothed;
  const auto t0 = std::chrono::steady_clock::now();
  pcl::MovingLeastSquares<pcl::PointXYZ, pcl::PointXYZ> mls;
  mls.setInputCloud(in);
  mls.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
  mls.setPolynomialOrder(2);
  mls.setSearchRadius(radius);
  mls.setNumberOfThreads(static_cast<unsigned>(tbb::info::default_concurrency()));
  mls.process(smoothed);
  Smoothed out{{}, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()};
  out.points.reserve(smoothed.size());
  for (const auto& p : smoothed) out.points.emplace_back(p.x, p.y, p.z);
  return out;
}
#endif

}  // namespace lsproj::perf

// ICP registration (spec §5.5): LSP and closest-point pairing recover a known rigid motion.
#include "engine/spacing.hpp"
#include "ops/register.hpp"
#include "ops/synthetic.hpp"

#include <doctest/doctest.h>

using namespace lsproj;

namespace {

// The source: another sample of the same surface, moved by `motion`.
Cloud moved_sample(const Eigen::Matrix4d& motion) {
  Cloud s = noisy_wave(1500, 0.15, 0.002, 31);
  for (std::size_t i = 0; i < s.size(); ++i) {
    const Vec3 p = motion.topLeftCorner<3, 3>() * s.point(i) + motion.topRightCorner<3, 1>();
    s.x[i] = p.x(), s.y[i] = p.y(), s.z[i] = p.z();
  }
  return s;
}

Cloud test_single_point() {
  Cloud c;
  c.push_point(0.5, -0.25, 2.0);
  return c;
}

}  // namespace

TEST_CASE("register: both pairings recover a 6 degree rotation and a shift of a noisy surface") {
  const Cloud target = noisy_wave(8000, 0.15, 0.002, 30);
  Eigen::Matrix4d motion = Eigen::Matrix4d::Identity();
  motion.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(6.0 * M_PI / 180, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  motion.topRightCorner<3, 1>() = Vec3(0.02, -0.01, 0.03);
  const Cloud source = moved_sample(motion);
  const Eigen::Matrix4d truth = motion.inverse();
  const auto prm = resolve(Params{}, estimate_spacing(target.view()));
  for (const Correspondence pairing : {Correspondence::lsp, Correspondence::closest_point}) {
    IcpOptions o;
    o.pairing = pairing;
    o.max_iters = 200;
    const IcpResult r = register_icp(source.view(), target.view(), prm, o, RunOptions{});
    const double rot = rotation_angle_between(r.transform, truth) * 180 / M_PI,
                 shift = translation_between(r.transform, truth);
    MESSAGE(std::string(pairing == Correspondence::lsp ? "lsp" : "closest")
            << ": " << r.iterations << " iterations, rms " << r.rms << ", rotation error " << rot
            << " deg, shift error " << shift);
    CHECK(rot < 0.5);
    CHECK(shift < 0.01);
    CHECK(r.rms_history.front() > r.rms);
    // A rigid motion: the rotation block orthonormal with determinant 1 (no scale, no reflection).
    const Eigen::Matrix3d rotation = r.transform.topLeftCorner<3, 3>();
    CHECK((rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).norm() < 1e-12);
    CHECK(rotation.determinant() == doctest::Approx(1.0).epsilon(1e-12));
  }
}

TEST_CASE("register: a source already in place stays in place, and the initial transform is used") {
  const Cloud target = noisy_wave(4000, 0.15, 0.0, 32);
  const auto prm = resolve(Params{}, estimate_spacing(target.view()));
  IcpOptions o;
  const IcpResult same = register_icp(target.view(), target.view(), prm, o, RunOptions{});
  CHECK(rotation_angle_between(same.transform, Eigen::Matrix4d::Identity()) < 1e-3);
  o.pairing = Correspondence::closest_point;  // every pair exact: rms 0 must count as converged
  const IcpResult exact = register_icp(target.view(), target.view(), prm, o, RunOptions{});
  CHECK(exact.rms < 1e-12);
  CHECK(exact.converged);
  CHECK(exact.iterations <= 3);
  const Cloud single = test_single_point();
  const IcpResult still = register_icp(single.view(), single.view(), prm, o, RunOptions{});
  CHECK(still.rms == 0.0);
  CHECK(still.converged);  // rms 0 from the start: converged, not run to the iteration limit
  CHECK(still.iterations == 2);
  o.pairing = Correspondence::lsp;
  CHECK(translation_between(same.transform, Eigen::Matrix4d::Identity()) < 1e-3);
  Eigen::Matrix4d shift = Eigen::Matrix4d::Identity();
  shift(0, 3) = 0.05;
  const Cloud source = moved_sample(shift);
  o.initial = shift.inverse();  // the exact answer as the start: ICP should barely move
  o.max_iters = 1;
  const IcpResult one = register_icp(source.view(), target.view(), prm, o, RunOptions{});
  CHECK(one.iterations == 1);
  CHECK(one.transform == o.initial);
}

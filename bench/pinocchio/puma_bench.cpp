// Side-by-side reference for gearbot's benchmarks: Pinocchio's RNEA, CRBA
// and ABA on the PUMA 560 of gearbot's preset (same DH geometry and mass
// properties, motor inertia as the diagonal `armature` Jm G^2: the
// diagonal-only approximation), built header-only with -O3.
//
// Prints, per algorithm, the median time per call over batches, and the
// RNEA torque at gearbot's benchmark state so scripts/bench.sh can check the
// two models agree (against gearbot's PUMA with every rotor on the base,
// which is exactly the armature model).
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/aba.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

namespace pin = pinocchio;

static pin::SE3 dh_post(double a, double alpha, double d) {
  // Joint frame -> standard-DH link frame: Tz(d) Tx(a) Rx(alpha).
  Eigen::Matrix3d r = Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitX()).toRotationMatrix();
  return pin::SE3(r, Eigen::Vector3d(a, 0.0, d));
}

int main() {
  const double H = M_PI / 2;
  const double a[6] = {0, 0.4318, 0.0203, 0, 0, 0};
  const double d[6] = {0, 0, 0.15005, 0.4318, 0, 0};
  const double alpha[6] = {H, 0, -H, H, -H, 0};
  const double mass[6] = {1.0, 17.4, 4.8, 0.82, 0.34, 0.09};
  const double com[6][3] = {{0, 0, 0}, {-0.3638, 0.006, 0.2275}, {-0.0203, -0.0141, 0.070},
                            {0, 0.019, 0}, {0, 0, 0}, {0, 0, 0.032}};
  const double inertia[6][3] = {{0.175, 0.35, 0.175}, {0.13, 0.524, 0.539}, {0.0735, 0.086, 0.0125},
                                {1.8e-3, 1.3e-3, 1.8e-3}, {0.3e-3, 0.4e-3, 0.3e-3}, {0.15e-3, 0.15e-3, 0.04e-3}};
  const double jm[6] = {200e-6, 200e-6, 200e-6, 33e-6, 33e-6, 33e-6};
  const double gear[6] = {-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686};

  pin::Model model;
  model.gravity.linear(Eigen::Vector3d(0, 0, -9.81));
  pin::JointIndex parent = 0;
  pin::SE3 placement = pin::SE3::Identity();
  for (int i = 0; i < 6; ++i) {
    parent = model.addJoint(parent, pin::JointModelRZ(), placement, "j" + std::to_string(i));
    // Link i's data are given in its DH frame; move them into the joint frame.
    pin::SE3 post = dh_post(a[i], alpha[i], d[i]);
    pin::Inertia in_link(mass[i], Eigen::Vector3d(com[i][0], com[i][1], com[i][2]),
                         Eigen::Vector3d(inertia[i][0], inertia[i][1], inertia[i][2]).asDiagonal().toDenseMatrix());
    model.appendBodyToJoint(parent, post.act(in_link), pin::SE3::Identity());
    model.armature[i] = jm[i] * gear[i] * gear[i];
    placement = post;
  }
  pin::Data data(model);

  // gearbot_bench::state(): q_i = sin(0.3 + 0.17 i), qd_i = 2 sin(0.3 + 0.17 (i+3)), qdd_i = 4 sin(0.3 + 0.17 (i+7))
  Eigen::VectorXd q(6), v(6), a_(6), tau(6);
  for (int i = 0; i < 6; ++i) {
    q[i] = std::sin(0.3 + 0.17 * i);
    v[i] = 2.0 * std::sin(0.3 + 0.17 * (i + 3));
    a_[i] = 4.0 * std::sin(0.3 + 0.17 * (i + 7));
  }
  tau = pin::rnea(model, data, q, v, a_);
  std::printf("rnea_tau");
  for (int i = 0; i < 6; ++i) std::printf(" %.12e", tau[i]);
  std::printf("\n");

  auto median_ns = [&](auto&& call) {
    const int batch = 20000, batches = 15;
    std::vector<double> per;
    for (int b = 0; b < batches; ++b) {
      auto t0 = std::chrono::steady_clock::now();
      for (int k = 0; k < batch; ++k) {
        q[0] += 1e-12;  // defeat hoisting; negligible on the result
        call();
      }
      auto t1 = std::chrono::steady_clock::now();
      per.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / batch);
    }
    std::sort(per.begin(), per.end());
    return per[per.size() / 2];
  };
  double sink = 0;
  double t_rnea = median_ns([&] { sink += pin::rnea(model, data, q, v, a_)[0]; });
  double t_crba = median_ns([&] { sink += pin::crba(model, data, q)(0, 0); });
  double t_aba = median_ns([&] { sink += pin::aba(model, data, q, v, tau)[0]; });
  std::printf("median_ns rnea %.1f crba %.1f aba %.1f\n", t_rnea, t_crba, t_aba);
  std::fprintf(stderr, "(sink %g)\n", sink);
  return 0;
}

// Pinocchio's forward dynamics (ABA) and its derivatives on telesync's 3-DOF slave, in C++, for
// comparison with `telesync bench` (forward dynamics f64 and with 3 derivative directions).
// Optional; not built by Cargo or CI. See README.md beside this file for how to build and run.
#include <pinocchio/algorithm/aba-derivatives.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/multibody.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

template <class F> double median_ns(F f, int batches, int batch) {
  for (int i = 0; i < batch; ++i) f();
  std::vector<double> samples;
  for (int b = 0; b < batches; ++b) {
    auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < batch; ++i) f();
    auto end = std::chrono::steady_clock::now();
    samples.push_back(std::chrono::duration<double, std::nano>(end - start).count() / batch);
  }
  std::sort(samples.begin(), samples.end());
  return samples[samples.size() / 2];
}

int main(int argc, char** argv) {
  // Batches of 1000 calls (200 by default; fewer under valgrind --tool=callgrind).
  const int batches = argc > 1 ? std::max(1, std::atoi(argv[1])) : 200;
  // models/slave_planar3.urdf, built as Pinocchio's URDF parser builds it (its joints about −z are
  // JointModelRevoluteUnaligned; the wheel's parser needs urdfdom headers it does not ship).
  pinocchio::Model model;
  const double lengths[3] = {0.2, 0.15, 0.102};
  const double masses[3] = {0.6, 0.4, 0.2};
  const double ixx[3] = {0.002, 0.00075, 0.00017340};
  const double iyy[3] = {9.0725625e-06, 6.048375e-06, 3.0241875e-06};
  pinocchio::JointIndex parent = 0;
  for (int i = 0; i < 3; ++i) {
    pinocchio::SE3 placement = pinocchio::SE3::Identity();
    if (i > 0) placement.translation() = Eigen::Vector3d(0.0, -lengths[i - 1], 0.0);
    parent = model.addJoint(parent, pinocchio::JointModelRevoluteUnaligned(0.0, 0.0, -1.0),
                            placement, "joint" + std::to_string(i + 1));
    Eigen::Matrix3d inertia = Eigen::Vector3d(ixx[i], iyy[i], ixx[i]).asDiagonal();
    model.appendBodyToJoint(parent, pinocchio::Inertia(masses[i],
                                                       Eigen::Vector3d(0.0, -lengths[i] / 2, 0.0),
                                                       inertia));
  }
  pinocchio::Data data(model);
  // The state of `telesync bench`'s forward dynamics: q = 0.3 + 0.1 i, v = 0.2 − 0.05 i,
  // τ = 0.5 − 0.1 i, viscous friction 0.05 N m s/rad subtracted from τ (Pinocchio's ABA has none).
  Eigen::VectorXd q(model.nq), v(model.nv), tau(model.nv);
  for (int i = 0; i < model.nv; ++i) {
    q[i] = 0.3 + 0.1 * i;
    v[i] = 0.2 - 0.05 * i;
    tau[i] = 0.5 - 0.1 * i - 0.05 * v[i];
  }
  double sink = 0.0;
  double aba = median_ns([&] { sink += pinocchio::aba(model, data, q, v, tau)[0]; }, batches,
                         1000);
  double derivatives = median_ns(
      [&] {
        pinocchio::computeABADerivatives(model, data, q, v, tau);
        sink += data.ddq_dq(0, 0);
      },
      batches, 1000);
  pinocchio::aba(model, data, q, v, tau);
  std::printf("pinocchio %s, %d joints, q̈ = [%.15g %.15g %.15g]\n", PINOCCHIO_VERSION, model.nv,
              data.ddq[0], data.ddq[1], data.ddq[2]);
  std::printf("aba:                    %8.1f ns\n", aba);
  std::printf("computeABADerivatives:  %8.1f ns (∂q̈/∂q, ∂q̈/∂q̇, M⁻¹: 3n directions)\n", derivatives);
  return sink == 12345.0;
}

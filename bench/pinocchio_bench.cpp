// Pinocchio C++ peer of `make bench`: Hogan's eq. (15) impedance law for the 6-D pose task,
// computed the way a Pinocchio user would, timed exactly like bench/harness.py's TEMPLATE.
//
//   pinocchio_bench STATES_FILE BATCHES REPS [--check OUT.bin]
//
// STATES_FILE: raw doubles, one record per state: q (n), qd (n), x0 (7: position, then the
// quaternion w, x, y, z of the desired orientation), v0 (6: v, ω), f_int (6: f, τ, the
// wrench ON the end-point BY the environment), all in the base frame; with -DRUNTIME_GAINS
// also M (36), B (36), K (36), row-major. Timing mode prints the harness's JSON line;
// --check writes tau (n doubles per state) to OUT.bin instead.
//
// Compile-time inputs (bench/pin_model.py writes both and builds this file):
//   -DIMPGEN_PIN_MODEL_HEADER="<arm>_model.hpp"  impgen_pin_model(), IMPGEN_PIN_NV (n, used
//       as the size of every fixed-size Eigen type below), the tip frame's name, friction;
//   -DCONST_GAINS_HEADER="<arm>_gains.hpp"  M_DIAG/B_DIAG/K_DIAG (IMPGEN_GAINS_DIAG = 1)
//       or M_MAT/B_MAT/K_MAT (row-major), unused with -DRUNTIME_GAINS; for n > 6 also KN,
//       BN (n×n, row-major) and Q_REST (n), the null-space posture impedance.
// Flags: -O3 -march=native -DNDEBUG -std=c++17 and Pinocchio's four Boost defines; header
// only (no -lpinocchio, no PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION).
//
// Per state (DESIGN.md conventions):
//   forwardKinematics(q, qd, 0); updateFramePlacement(tip); computeJointJacobians;
//   J = getFrameJacobian(tip, LOCAL_WORLD_ALIGNED)  (6×n, rows v then ω);
//   G = getFrameClassicalAcceleration(tip, LOCAL_WORLD_ALIGNED)  (= J̇·qd at qdd = 0);
//   I = crba (lower triangle filled); h = nonLinearEffects (C + S) + V(qd) (URDF friction);
//   e = (p0 − p, log3(R0·Rᵀ)); V = J·qd; a* = M⁻¹(K e + B(v0 − V) + f_int);
//   n = 6: qdd* = J⁻¹(a* − G) (partial-pivot LU), tau = I·qdd* + h − Jᵀ f_int;
//   n > 6: tau0 = K_n(q_rest − q) − B_n qd, Λ = (J I⁻¹ Jᵀ)⁻¹,
//          tau = Jᵀ Λ (a* − G − J I⁻¹ tau0) + h − Jᵀ f_int + tau0.
// No singularity handling (the states are drawn away from singular J); the law returns 0.

#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>

#include IMPGEN_PIN_MODEL_HEADER
#include CONST_GAINS_HEADER

#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/frames.hpp"
#include "pinocchio/algorithm/jacobian.hpp"
#include "pinocchio/algorithm/kinematics.hpp"
#include "pinocchio/algorithm/rnea.hpp"
#if __has_include("pinocchio/spatial/explog.hpp")
#include "pinocchio/spatial/explog.hpp"  // Pinocchio 2/3
#else
#include "pinocchio/spatial.hpp"  // Pinocchio 4: log3 is in the spatial module
#endif

constexpr int NV = IMPGEN_PIN_NV;
static_assert(NV >= 6, "the pose task needs at least 6 joints");
static_assert(IMPGEN_GAINS_NV == NV, "gains header written for another arm");
constexpr bool REDUNDANT = NV > 6;
#ifdef RUNTIME_GAINS
constexpr int REC = 2 * NV + 7 + 6 + 6 + 3 * 36;
#else
constexpr int REC = 2 * NV + 7 + 6 + 6;
#endif

typedef Eigen::Matrix<double, NV, 1> VecN;
typedef Eigen::Matrix<double, NV, NV> MatN;
typedef Eigen::Matrix<double, 6, NV> Mat6N;
typedef Eigen::Matrix<double, NV, 6> MatN6;
typedef Eigen::Matrix<double, 6, 1> Vec6;
typedef Eigen::Matrix<double, 6, 6> Mat6;
typedef Eigen::Matrix<double, 6, 6, Eigen::RowMajor> Mat6R;
typedef Eigen::Matrix<double, NV, NV, Eigen::RowMajor> MatNR;

struct Law {
  pinocchio::Model model;
  pinocchio::Data data;
  pinocchio::FrameIndex tip;
  VecN zero;
  Mat6N J;
#ifndef RUNTIME_GAINS
#if IMPGEN_GAINS_DIAG
  Vec6 minv, minv_k, minv_b;  // diagonals of M⁻¹, M⁻¹K, M⁻¹B
#else
  Mat6 minv, minv_k, minv_b;
#endif
#endif
  MatN kn, bn;
  VecN q_rest;

  Law() : model(impgen_pin_model()), data(model) {
    tip = model.getFrameId(IMPGEN_PIN_TIP_FRAME);
    if (model.nq != NV || model.nv != NV || tip >= model.frames.size()) {
      std::fprintf(stderr, "model header inconsistent\n");
      std::exit(2);
    }
    zero.setZero();
    J.setZero();
#ifndef RUNTIME_GAINS
#if IMPGEN_GAINS_DIAG
    for (int i = 0; i < 6; ++i) {
      minv[i] = 1.0 / M_DIAG[i];
      minv_k[i] = K_DIAG[i] / M_DIAG[i];
      minv_b[i] = B_DIAG[i] / M_DIAG[i];
    }
#else
    Mat6 M = Eigen::Map<const Mat6R>(M_MAT);
    minv = M.llt().solve(Mat6::Identity());
    minv_k = minv * Eigen::Map<const Mat6R>(K_MAT);
    minv_b = minv * Eigen::Map<const Mat6R>(B_MAT);
#endif
#endif
#if IMPGEN_PIN_NV > 6
    kn = Eigen::Map<const MatNR>(KN);
    bn = Eigen::Map<const MatNR>(BN);
    q_rest = Eigen::Map<const VecN>(Q_REST);
#else
    kn.setZero();
    bn.setZero();
    q_rest.setZero();
#endif
  }

  // One state record in, tau (n) out; returns a status (always 0).
  __attribute__((noinline)) int operator()(const double *rec, double *tau_out) {
    using namespace pinocchio;
    Eigen::Map<const VecN> q(rec), v(rec + NV);
    Eigen::Map<const Eigen::Vector3d> p0(rec + 2 * NV);
    const double *quat = rec + 2 * NV + 3;
    Eigen::Map<const Vec6> v0(rec + 2 * NV + 7), f_int(rec + 2 * NV + 13);

    forwardKinematics(model, data, q, v, zero);
    updateFramePlacement(model, data, tip);
    computeJointJacobians(model, data);  // from data.oMi of forwardKinematics
    getFrameJacobian(model, data, tip, LOCAL_WORLD_ALIGNED, J);
    const Vec6 G = getFrameClassicalAcceleration(model, data, tip, LOCAL_WORLD_ALIGNED).toVector();
    const SE3 &oMtip = data.oMf[tip];

    Vec6 e;
    Eigen::Quaterniond quat0(quat[0], quat[1], quat[2], quat[3]);
    quat0.normalize();
    e.head<3>() = p0 - oMtip.translation();
    e.tail<3>() = log3(Eigen::Matrix3d(quat0.toRotationMatrix() * oMtip.rotation().transpose()));
    const Vec6 dv = v0 - J * v;  // V0 − V

    crba(model, data, q);
    data.M.triangularView<Eigen::StrictlyLower>() =
        data.M.transpose().triangularView<Eigen::StrictlyLower>();
    const MatN I = data.M;
    VecN h = nonLinearEffects(model, data, q, v);
#if IMPGEN_PIN_HAS_VISCOUS
    h += Eigen::Map<const VecN>(IMPGEN_PIN_VISCOUS).cwiseProduct(v);
#endif
#if IMPGEN_PIN_HAS_COULOMB
    h += Eigen::Map<const VecN>(IMPGEN_PIN_COULOMB)
             .cwiseProduct((v / IMPGEN_PIN_COULOMB_EPS).array().tanh().matrix());
#endif

#ifdef RUNTIME_GAINS
    Eigen::Map<const Mat6R> Mg(rec + 2 * NV + 19), Bg(rec + 2 * NV + 55), Kg(rec + 2 * NV + 91);
    const Vec6 a_star = Mat6(Mg).llt().solve(Kg * e + Bg * dv + f_int);
#elif IMPGEN_GAINS_DIAG
    const Vec6 a_star = minv_k.cwiseProduct(e) + minv_b.cwiseProduct(dv) + minv.cwiseProduct(f_int);
#else
    const Vec6 a_star = minv_k * e + minv_b * dv + minv * f_int;
#endif

    Eigen::Map<VecN> tau(tau_out);
    if constexpr (!REDUNDANT) {
      const VecN qdd = J.partialPivLu().solve(a_star - G);
      tau.noalias() = I * qdd;
      tau += h;
      tau.noalias() -= J.transpose() * f_int;
    } else {
      const Eigen::LLT<MatN> llt(I);
      const MatN6 Y_Jt = llt.solve(J.transpose());  // I⁻¹ Jᵀ
      const Mat6 W = J * Y_Jt;                        // mobility J I⁻¹ Jᵀ
      VecN tau0 = kn * (q_rest - q);
      tau0.noalias() -= bn * v;
      const Vec6 rhs = a_star - G - J * llt.solve(tau0);
      const Vec6 lam = W.llt().solve(rhs);  // Λ (a* − G − J I⁻¹ tau0)
      tau.noalias() = J.transpose() * (lam - f_int);
      tau += h + tau0;
    }
    return 0;
  }
};

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return 1e9 * (double)t.tv_sec + (double)t.tv_nsec;
}

int main(int argc, char **argv) {
  if (argc != 4 && !(argc == 6 && std::strcmp(argv[4], "--check") == 0)) {
    std::fprintf(stderr, "usage: %s STATES_FILE BATCHES REPS [--check OUT.bin]\n", argv[0]);
    return 2;
  }
  FILE *fh = std::fopen(argv[1], "rb");
  long states, b, s, batches = std::atol(argv[2]), reps = std::atol(argv[3]);
  double out[NV], sink = 0.0;
  int status_sum = 0;
  if (!fh || batches < 1 || reps < 1) return 2;
  std::fseek(fh, 0, SEEK_END);
  const long bytes = std::ftell(fh);
  states = bytes / (long)(sizeof(double) * REC);
  std::rewind(fh);
  if (states < 1 || bytes != states * (long)(sizeof(double) * REC)) {
    std::fprintf(stderr, "%s: %ld bytes is not a whole number of %d-double records\n",
                 argv[1], bytes, REC);
    return 2;
  }
  std::vector<double> data((size_t)REC * (size_t)states), times((size_t)batches);
  if (std::fread(data.data(), sizeof(double) * REC, (size_t)states, fh) != (size_t)states)
    return 2;
  std::fclose(fh);
  Law law;

  if (argc == 6) {  // --check OUT.bin: tau of every state
    std::vector<double> taus((size_t)NV * (size_t)states);
    for (s = 0; s < states; ++s) status_sum += law(data.data() + s * REC, taus.data() + s * NV);
    FILE *fo = std::fopen(argv[5], "wb");
    if (!fo || std::fwrite(taus.data(), sizeof(double) * NV, (size_t)states, fo) != (size_t)states)
      return 2;
    std::fclose(fo);
    return status_sum != 0;
  }

  for (b = -batches / 10; b < batches; ++b) {  // the first tenth warms up
    double t0 = now();
    long r;
    for (r = 0; r < reps; ++r) {
      for (s = 0; s < states; ++s) {
        status_sum += law(data.data() + s * REC, out);
        sink += out[0];
      }
    }
    if (b >= 0) times[b] = (now() - t0) / (double)(reps * states);
  }
  std::sort(times.begin(), times.end());
  std::printf("{\"median_ns\": %.2f, \"min_ns\": %.2f, \"states\": %ld, \"status_sum\": %d, \"sink\": %g}\n",
              times[batches / 2], times[0], states, status_sum, sink);
  return 0;
}

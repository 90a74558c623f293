// Pinocchio C++ peer of `make bench`: Hogan's eq. (15) impedance law for the 6-D pose task,
// computed the way a Pinocchio user would, timed exactly like bench/harness.py's TEMPLATE.
//
//   pinocchio_bench MODEL_FILE STATES_FILE BATCHES REPS [--check OUT.bin]
//
// One binary for every arm and both gain modes, built once (bench/pin_model.py caches it by
// a hash of this file, the compiler and the flags). MODEL_FILE (text, written by
// bench/pin_model.py's write_model_file) holds the base→tip chain in the base frame (joints,
// placements, inertias, friction, the tip frame, gravity) and the gains: either constant M,
// B, K (6×6 row-major; diagonal ones take the diagonal path) or "runtime", then for n > 6
// the null-space posture impedance K_n, B_n (n×n) and q_rest (n). The law is a template on
// n (fixed-size Eigen types, instantiated for n = 6 and 7) and on the gain mode.
//
// STATES_FILE: raw doubles, one record per state: q (n), qd (n), x0 (7: position, then the
// quaternion w, x, y, z of the desired orientation), v0 (6: v, ω), f_int (6: f, τ, the
// wrench ON the end-point BY the environment), all in the base frame; with run-time gains
// also M (36), B (36), K (36), row-major. Timing mode prints the harness's JSON line;
// --check writes tau (n doubles per state) to OUT.bin instead.
//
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
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>

#if __has_include("pinocchio/multibody/model.hpp")
#include "pinocchio/multibody/model.hpp"  // Pinocchio 2/3
#else
#include "pinocchio/multibody.hpp"  // Pinocchio 4
#endif
#include "pinocchio/multibody/joint.hpp"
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

static void fail(const char *what) {
  std::fprintf(stderr, "pinocchio_bench: %s\n", what);
  std::exit(2);
}

// The model file, token by token (see bench/pin_model.py, write_model_file).
struct Reader {
  FILE *fh;
  explicit Reader(const char *path) : fh(std::fopen(path, "r")) {
    if (!fh) fail("cannot open the model file");
  }
  ~Reader() { std::fclose(fh); }
  std::string word() {
    char buf[64];
    if (std::fscanf(fh, "%63s", buf) != 1) fail("model file: unexpected end");
    return buf;
  }
  void expect(const char *key) {
    if (word() != key) fail("model file: keys out of order");
  }
  double num() {
    double x;
    if (std::fscanf(fh, "%lf", &x) != 1) fail("model file: expected a number");
    return x;
  }
  Eigen::Vector3d vec3() { Eigen::Vector3d v; for (int i = 0; i < 3; ++i) v[i] = num(); return v; }
  Eigen::Matrix3d mat3() {
    Eigen::Matrix3d m;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) m(i, j) = num();
    return m;
  }
  std::vector<double> nums(int count) {
    std::vector<double> v((size_t)count);
    for (double &x : v) x = num();
    return v;
  }
};

// Everything the model file says, read once.
struct Setup {
  pinocchio::Model model;
  std::vector<double> viscous, coulomb;
  double coulomb_eps = 0.01;
  bool runtime = false, diag = true;
  std::vector<double> M, B, K, KN, BN, q_rest;  // row-major
};

static pinocchio::JointModel joint_model(const std::string &kind, const Eigen::Vector3d &axis) {
  using namespace pinocchio;
  if (kind == "RX") return JointModelRX();
  if (kind == "RY") return JointModelRY();
  if (kind == "RZ") return JointModelRZ();
  if (kind == "RevoluteUnaligned") return JointModelRevoluteUnaligned(axis);
  if (kind == "PX") return JointModelPX();
  if (kind == "PY") return JointModelPY();
  if (kind == "PZ") return JointModelPZ();
  if (kind == "PrismaticUnaligned") return JointModelPrismaticUnaligned(axis);
  fail("model file: unknown joint kind");
  return JointModelRX();
}

static Setup read_setup(const char *path) {
  using namespace pinocchio;
  Setup s;
  Reader r(path);
  r.expect("impgen-pin-model");
  if (r.num() != 1) fail("model file: unknown version");
  r.expect("n");
  const int n = (int)r.num();
  for (int k = 0; k < n; ++k) {
    r.expect("joint");
    const std::string name = r.word(), kind = r.word();
    const Eigen::Vector3d axis = r.vec3();
    const int parent = (int)r.num();
    const Eigen::Matrix3d R = r.mat3();
    const Eigen::Vector3d p = r.vec3();
    const double mass = r.num();
    const Eigen::Vector3d lever = r.vec3();
    const Eigen::Matrix3d I_com = r.mat3();
    s.viscous.push_back(r.num());
    s.coulomb.push_back(r.num());
    const JointIndex j = s.model.addJoint((JointIndex)parent, joint_model(kind, axis), SE3(R, p), name);
    s.model.appendBodyToJoint(j, Inertia(mass, lever, I_com), SE3::Identity());
  }
  r.expect("tip");
  const int tip_parent = (int)r.num();
  const Eigen::Matrix3d R = r.mat3();
  const Eigen::Vector3d p = r.vec3();
  s.model.addFrame(Frame("tip", (JointIndex)tip_parent, SE3(R, p), OP_FRAME));
  r.expect("gravity");
  s.model.gravity = Motion(r.vec3(), Eigen::Vector3d::Zero());
  r.expect("coulomb_eps");
  s.coulomb_eps = r.num();
  r.expect("gains");
  const std::string mode = r.word();
  s.runtime = mode == "runtime";
  if (!s.runtime) {
    if (mode != "constant") fail("model file: gains must be constant or runtime");
    s.M = r.nums(36);
    s.B = r.nums(36);
    s.K = r.nums(36);
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j)
        if (i != j && (s.M[6 * i + j] != 0 || s.B[6 * i + j] != 0 || s.K[6 * i + j] != 0))
          s.diag = false;
  }
  if (n > 6) {
    r.expect("null_space");
    s.KN = r.nums(n * n);
    s.BN = r.nums(n * n);
    s.q_rest = r.nums(n);
  }
  return s;
}

template <int NV, bool RUNTIME>
struct Law {
  static_assert(NV >= 6, "the pose task needs at least 6 joints");
  static constexpr bool REDUNDANT = NV > 6;
  static constexpr int REC = 2 * NV + 7 + 6 + 6 + (RUNTIME ? 3 * 36 : 0);
  typedef Eigen::Matrix<double, NV, 1> VecN;
  typedef Eigen::Matrix<double, NV, NV> MatN;
  typedef Eigen::Matrix<double, 6, NV> Mat6N;
  typedef Eigen::Matrix<double, NV, 6> MatN6;
  typedef Eigen::Matrix<double, 6, 1> Vec6;
  typedef Eigen::Matrix<double, 6, 6> Mat6;
  typedef Eigen::Matrix<double, 6, 6, Eigen::RowMajor> Mat6R;
  typedef Eigen::Matrix<double, NV, NV, Eigen::RowMajor> MatNR;

  pinocchio::Model model;
  pinocchio::Data data;
  pinocchio::FrameIndex tip;
  VecN zero;
  Mat6N J;
  bool diag, has_viscous, has_coulomb;
  Vec6 minv_d, minv_k_d, minv_b_d;  // diagonals of M⁻¹, M⁻¹K, M⁻¹B (diagonal gains)
  Mat6 minv, minv_k, minv_b;        // the same, full
  VecN viscous, coulomb;
  double coulomb_eps;
  MatN kn, bn;
  VecN q_rest;

  explicit Law(const Setup &s) : model(s.model), data(model), coulomb_eps(s.coulomb_eps) {
    tip = model.getFrameId("tip");
    if (model.nq != NV || model.nv != NV || tip >= model.frames.size()) fail("model inconsistent");
    zero.setZero();
    J.setZero();
    viscous = Eigen::Map<const VecN>(s.viscous.data());
    coulomb = Eigen::Map<const VecN>(s.coulomb.data());
    has_viscous = viscous.any();
    has_coulomb = coulomb.any();
    diag = s.diag;
    if (!RUNTIME) {
      const Mat6 M = Eigen::Map<const Mat6R>(s.M.data());
      minv = M.llt().solve(Mat6::Identity());
      minv_k = minv * Eigen::Map<const Mat6R>(s.K.data());
      minv_b = minv * Eigen::Map<const Mat6R>(s.B.data());
      for (int i = 0; i < 6; ++i) {
        minv_d[i] = 1.0 / M(i, i);
        minv_k_d[i] = s.K[7 * i] / M(i, i);
        minv_b_d[i] = s.B[7 * i] / M(i, i);
      }
    }
    if (REDUNDANT) {
      kn = Eigen::Map<const MatNR>(s.KN.data());
      bn = Eigen::Map<const MatNR>(s.BN.data());
      q_rest = Eigen::Map<const VecN>(s.q_rest.data());
    } else {
      kn.setZero();
      bn.setZero();
      q_rest.setZero();
    }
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
    e.template head<3>() = p0 - oMtip.translation();
    e.template tail<3>() = log3(Eigen::Matrix3d(quat0.toRotationMatrix() * oMtip.rotation().transpose()));
    const Vec6 dv = v0 - J * v;  // V0 − V

    crba(model, data, q);
    data.M.template triangularView<Eigen::StrictlyLower>() =
        data.M.transpose().template triangularView<Eigen::StrictlyLower>();
    const MatN I = data.M;
    VecN h = nonLinearEffects(model, data, q, v);
    if (has_viscous) h += viscous.cwiseProduct(v);
    if (has_coulomb) h += coulomb.cwiseProduct((v / coulomb_eps).array().tanh().matrix());

    Vec6 a_star;
    if (RUNTIME) {
      Eigen::Map<const Mat6R> Mg(rec + 2 * NV + 19), Bg(rec + 2 * NV + 55), Kg(rec + 2 * NV + 91);
      a_star = Mat6(Mg).llt().solve(Kg * e + Bg * dv + f_int);
    } else if (diag) {
      a_star = minv_k_d.cwiseProduct(e) + minv_b_d.cwiseProduct(dv) + minv_d.cwiseProduct(f_int);
    } else {
      a_star = minv_k * e + minv_b * dv + minv * f_int;
    }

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

template <int NV, bool RUNTIME>
static int run(const Setup &setup, int argc, char **argv) {
  typedef Law<NV, RUNTIME> L;
  const int REC = L::REC;
  FILE *fh = std::fopen(argv[2], "rb");
  long states, b, s, batches = std::atol(argv[3]), reps = std::atol(argv[4]);
  double out[NV], sink = 0.0;
  int status_sum = 0;
  if (!fh || batches < 1 || reps < 1) return 2;
  std::fseek(fh, 0, SEEK_END);
  const long bytes = std::ftell(fh);
  states = bytes / (long)(sizeof(double) * REC);
  std::rewind(fh);
  if (states < 1 || bytes != states * (long)(sizeof(double) * REC)) {
    std::fprintf(stderr, "%s: %ld bytes is not a whole number of %d-double records\n",
                 argv[2], bytes, REC);
    return 2;
  }
  std::vector<double> data((size_t)REC * (size_t)states), times((size_t)batches);
  if (std::fread(data.data(), sizeof(double) * REC, (size_t)states, fh) != (size_t)states)
    return 2;
  std::fclose(fh);
  L law(setup);

  if (argc == 7) {  // --check OUT.bin: tau of every state
    std::vector<double> taus((size_t)NV * (size_t)states);
    for (s = 0; s < states; ++s) status_sum += law(data.data() + s * REC, taus.data() + s * NV);
    FILE *fo = std::fopen(argv[6], "wb");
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

int main(int argc, char **argv) {
  if (argc != 5 && !(argc == 7 && std::strcmp(argv[5], "--check") == 0)) {
    std::fprintf(stderr, "usage: %s MODEL_FILE STATES_FILE BATCHES REPS [--check OUT.bin]\n",
                 argv[0]);
    return 2;
  }
  const Setup setup = read_setup(argv[1]);
  switch (setup.model.nv * 2 + (setup.runtime ? 1 : 0)) {
    case 12: return run<6, false>(setup, argc, argv);
    case 13: return run<6, true>(setup, argc, argv);
    case 14: return run<7, false>(setup, argc, argv);
    case 15: return run<7, true>(setup, argc, argv);
    default: fail("built for n = 6 and 7 only (add a case to main)");
  }
  return 2;
}

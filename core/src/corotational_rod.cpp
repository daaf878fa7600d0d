#include "pliant/core/corotational_rod.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "linear_assembly.h"
#include "pliant/core/rotation.h"

namespace pliant::core {
namespace {

using Matrix3d = Eigen::Matrix3d;
using Vector3d = Eigen::Vector3d;
using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector12d = Eigen::Matrix<double, 12, 1>;
using Matrix12d = Eigen::Matrix<double, 12, 12>;

// Backward error below which a stalled Newton iteration counts as converged: round-off.
constexpr double kAcceptFloor = 1e-13;

// eta(t) = (1 - (t/2) cot(t/2)) / t^2 and mu(t) = eta'(t) / t (Battini & Pacoste 2002, eq. 54),
// with their series below the angle where the closed forms lose digits to cancellation.
double Eta(double t) {
  if (t < 1e-2) return 1.0 / 12.0 + t * t / 720.0 + t * t * t * t / 30240.0;
  const double h = 0.5 * t;
  return (1.0 - h * std::cos(h) / std::sin(h)) / (t * t);
}
double Mu(double t) {
  if (t < 5e-2) return 1.0 / 360.0 + t * t / 7560.0 + t * t * t * t / 201600.0;
  const double s = std::sin(0.5 * t);
  return (t * (t + std::sin(t)) - 8.0 * s * s) / (4.0 * t * t * t * t * s * s);
}

// K_h = d(T_s^-T(theta) m) / d(spin): the change of the spin-variable moments with the local
// rotation at fixed local moment m (Battini & Pacoste 2002, eq. 53).
Matrix3d RotationMomentStiffness(const Vector3d& theta, const Vector3d& m, const Matrix3d& t_inv) {
  const double t = theta.norm();
  const Matrix3d s = Skew(theta);
  const Matrix3d a = Eta(t) * (theta * m.transpose() - 2.0 * m * theta.transpose() +
                               theta.dot(m) * Matrix3d::Identity()) +
                     Mu(t) * (s * s * m) * theta.transpose() - 0.5 * Skew(m);
  return a * t_inv;
}

}  // namespace

namespace {

using Kinematics = internal::CorotationalElementKinematics;

// Steps 1-7 of CorotationalElementForce: the frame, the local deformations and moments, the
// global internal force; what the tangent (step 8) needs is kept in `k`.
void ElementKinematicsAndForce(const Vector3d& chord, double stretch, const Matrix3d& rg1,
                               const Matrix3d& rg2, const Matrix3d& r0, double ka,
                               const Matrix6d& krot, Kinematics* k, Vector12d* force) {
  // 1. Co-rotated frame: r1 along the current chord, r3 normal to r1 and the mean of the nodal
  //    images of the rest e2 axis (Battini & Pacoste eqs. 17-20).
  const Vector3d& d = chord;
  const double ln = d.norm();
  k->r1 = d / ln;
  const Vector3d& r1 = k->r1;
  k->q1 = rg1 * r0.col(1);
  k->q2 = rg2 * r0.col(1);
  const Vector3d &q1 = k->q1, &q2 = k->q2;
  k->q = 0.5 * (q1 + q2);
  const Vector3d& q = k->q;
  k->r3 = r1.cross(q).normalized();
  const Vector3d& r3 = k->r3;
  k->r2 = r3.cross(r1);
  const Vector3d& r2 = k->r2;
  Matrix3d& rr = k->rr;
  rr.col(0) = r1;
  rr.col(1) = r2;
  rr.col(2) = r3;

  // 2. Local deformations: elongation and the two end rotations relative to the frame.
  k->th1 = LogSO3(rr.transpose() * rg1 * r0);
  k->th2 = LogSO3(rr.transpose() * rg2 * r0);
  const Vector3d &th1 = k->th1, &th2 = k->th2;
  const double ubar = stretch;

  // 3. Local internal forces of the linear element (axial force, end moments).
  k->n_axial = ka * ubar;
  const double n_axial = k->n_axial;
  Vector6d th;
  th << th1, th2;
  k->mbar = krot * th;
  const Vector6d& mbar = k->mbar;
  k->ti1 = TangentInverse(th1);
  k->ti2 = TangentInverse(th2);
  const Matrix3d &ti1 = k->ti1, &ti2 = k->ti2;
  const Vector3d m1 = ti1.transpose() * mbar.head<3>();
  const Vector3d m2 = ti2.transpose() * mbar.tail<3>();

  // 4. G^T: spin of the co-rotated frame per global DOF, in local components (eq. 27). Its 3 x 3
  //    blocks times E^T (the blocks of G^T E^T, written `g` below) are rank one or two in the frame
  //    axes: (u1) rows (eta r3, r3, -r2) / l, (w1) row 0 only: a1 = (e12 r1 - e11 r2) / 2,
  //    (u2) minus the u1 block, (w2) row 0 only: a2. Everything below is built from these outer
  //    products instead of the dense 3 x 12 products of the paper's notation (measured: 1.0
  //    against 1.4 us per element with the tangent; the same quantities to 5e-15 relative on 2000
  //    random elements, and against finite differences in corotational_element_test.cpp).
  k->inv_l = 1.0 / ln;
  const double inv_l = k->inv_l;
  k->qx = r1.dot(q);  // q in local axes (qz ~ 0)
  k->qy = r2.dot(q);
  k->qz = r3.dot(q);
  const double qy = k->qy;
  k->eta = k->qx / qy;
  const double eta = k->eta;
  const double e11 = r1.dot(q1) / qy, e12 = r2.dot(q1) / qy;
  const double e21 = r1.dot(q2) / qy, e22 = r2.dot(q2) / qy;
  k->a1 = 0.5 * (e12 * r1 - e11 * r2);
  k->a2 = 0.5 * (e22 * r1 - e21 * r2);
  const Vector3d &a1 = k->a1, &a2 = k->a2;
  Matrix3d& g0 = k->g0;  // the u1 block of G^T E^T (the u2 block is -g0)
  g0.row(0) = (eta * inv_l) * r3.transpose();
  g0.row(1) = inv_l * r3.transpose();
  g0.row(2) = -inv_l * r2.transpose();

  k->mu = m1 + m2;  // local components
  const Vector3d& mu = k->mu;
  //    G^T E^T applied to mu: the u1 block is h_u1 = (-mu_z r2 + (mu_y + mu_x eta) r3) / l.
  k->c = mu(1) + mu(0) * eta;
  const double c = k->c;
  k->h_u1 = (-mu(2) * r2 + c * r3) * inv_l;
  const Vector3d& h_u1 = k->h_u1;
  k->s1 = rr * m1;  // end moments in global components
  k->s2 = rr * m2;
  const Vector3d &s1 = k->s1, &s2 = k->s2;

  // 7. Global internal force f_g = B_a^T f_a = n r^T + (P E^T)^T m.
  Vector12d& f = *force;
  f.segment<3>(0) = -n_axial * r1 - h_u1;
  f.segment<3>(3) = s1 - mu(0) * a1;
  f.segment<3>(6) = n_axial * r1 + h_u1;
  f.segment<3>(9) = s2 - mu(0) * a2;
}

// Step 8 of CorotationalElementForce from the kinematics of steps 1-7.
void ElementTangent(const Kinematics& kin, double ka, const Matrix6d& krot, Matrix12d* tangent) {
  const Vector3d &r1 = kin.r1, &r2 = kin.r2, &r3 = kin.r3, &q1 = kin.q1, &q2 = kin.q2, &q = kin.q;
  const Vector3d &th1 = kin.th1, &th2 = kin.th2, &a1 = kin.a1, &a2 = kin.a2, &mu = kin.mu;
  const Vector3d &h_u1 = kin.h_u1, &s1 = kin.s1, &s2 = kin.s2;
  const Matrix3d &rr = kin.rr, &ti1 = kin.ti1, &ti2 = kin.ti2, &g0 = kin.g0;
  const Vector6d& mbar = kin.mbar;
  const double inv_l = kin.inv_l, qx = kin.qx, qy = kin.qy, qz = kin.qz, eta = kin.eta;
  const double c = kin.c, n_axial = kin.n_axial;
  // 5.-6. B_a = [r; P E^T] maps global increments (u1, w1, u2, w2) to (ubar, spins), with
  //    P E^T = [0 E^T 0 0; 0 0 0 E^T] - [G^T E^T; G^T E^T] (E^T = rr^T on each node's block).
  Eigen::Matrix<double, 6, 12> pet;
  for (int half = 0; half < 2; ++half) {
    auto rows = pet.middleRows<3>(3 * half);
    rows.block<3, 3>(0, 0) = -g0;
    rows.block<3, 3>(0, 3).setZero();
    rows.block<3, 3>(0, 6) = g0;
    rows.block<3, 3>(0, 9).setZero();
    rows.block<1, 3>(0, 3) = -a1.transpose();
    rows.block<1, 3>(0, 9) = -a2.transpose();
    rows.block<3, 3>(0, half == 0 ? 3 : 9) += rr.transpose();
  }

  // 8. Consistent tangent K_g = B_a^T K_a B_a + K_m (eqs. 47-57).
  //    K_a is block diagonal (axial 1 x 1, rotations 6 x 6), so B_a^T K_a B_a splits into
  //    ka r^T r + (P E^T)^T K_rot (P E^T).
  Matrix6d krr;
  krr.block<3, 3>(0, 0) = ti1.transpose() * krot.block<3, 3>(0, 0) * ti1 +
                          RotationMomentStiffness(th1, mbar.head<3>(), ti1);
  krr.block<3, 3>(0, 3) = ti1.transpose() * krot.block<3, 3>(0, 3) * ti2;
  krr.block<3, 3>(3, 0) = ti2.transpose() * krot.block<3, 3>(3, 0) * ti1;
  krr.block<3, 3>(3, 3) = ti2.transpose() * krot.block<3, 3>(3, 3) * ti2 +
                          RotationMomentStiffness(th2, mbar.tail<3>(), ti2);
  //    (lazyProduct: at these sizes Eigen would otherwise take its cache-blocked GEMM path, whose
  //    set-up costs more than the product.)
  const Eigen::Matrix<double, 6, 12> kpet = krr.lazyProduct(pet);
  Matrix12d& k = *tangent;
  k.noalias() = pet.transpose().lazyProduct(kpet);
  //    Axial stiffness ka r^T r and the axial force times the rotation of the chord, D N.
  const Matrix3d dr = (Matrix3d::Identity() - r1 * r1.transpose()) * inv_l;
  const Matrix3d axial = ka * (r1 * r1.transpose()) + n_axial * dr;
  k.block<3, 3>(0, 0) += axial;
  k.block<3, 3>(6, 6) += axial;
  k.block<3, 3>(0, 6) -= axial;
  k.block<3, 3>(6, 0) -= axial;
  //    Moments times the change of E P^T: E P^T m = [0; Rr m1; 0; Rr m2] - h with
  //    h = E G (m1 + m2). Both parts are differentiated exactly through the frame spin
  //    dw_r = W dd (W = Rr G^T E^T) and the nodal spins; this replaces the E Q G^T E^T + E G a r
  //    terms of the paper, which leave out the change of eta and of the frame axes in h.
  //    Per node block j (u1, w1, u2, w2; the u2 blocks are minus the u1 blocks unless said):
  //      W_j        = Rr g_j:        ((eta r1 + r2) r3^T - r3 r2^T) / l,  r1 a1^T,  .., r1 a2^T
  //      dr2/dd_j   = -S(r2) W_j:    (eta r3 r3^T + r1 r2^T) / l,  r3 a1^T,  .., r3 a2^T
  //      dr3/dd_j   = -S(r3) W_j:    (r1 - eta r2) r3^T / l,  -r2 a1^T,  .., -r2 a2^T
  //      dq/dd_j    = -S(q_i) / 2 at w_i, 0 at the translations
  //    and the derivatives of q_x = r1.q, q_y = r2.q, eta = q_x / q_y and h follow by the product
  //    rule.
  using Row3 = Eigen::Matrix<double, 1, 3>;
  const Matrix3d w0 = ((eta * r1 + r2) * r3.transpose() - r3 * r2.transpose()) * inv_l;
  const Matrix3d b0 = (eta * r3 * r3.transpose() + r1 * r2.transpose()) * inv_l;
  const Vector3d c0v = (r1 - eta * r2) * inv_l;  // dr3/dd_u1 = c0v r3^T
  //    d q_x and d q_y per block.
  const Row3 qx_u = -((q - qx * r1) * inv_l).transpose();
  const Row3 qx_w1 = -0.5 * r1.cross(q1).transpose(), qx_w2 = -0.5 * r1.cross(q2).transpose();
  const Row3 qy_u = q.transpose() * b0;
  const Row3 qy_w1 = -0.5 * r2.cross(q1).transpose() + qz * a1.transpose();
  const Row3 qy_w2 = -0.5 * r2.cross(q2).transpose() + qz * a2.transpose();
  const double iqy2 = 1.0 / (qy * qy);
  const Row3 eta_u = (qx_u * qy - qx * qy_u) * iqy2;
  const Row3 eta_w1 = (qx_w1 * qy - qx * qy_w1) * iqy2;
  const Row3 eta_w2 = (qx_w2 * qy - qx * qy_w2) * iqy2;
  //    dh_u1/dd: -h_u1 r / l + (-mu_z dr2 + c dr3 + mu_x r3 deta) / l.
  const Matrix3d hu = (h_u1 * r1.transpose() - mu(2) * b0 + c * c0v * r3.transpose() +
                       mu(0) * r3 * eta_u) * inv_l;
  const Matrix3d hw1 = (-mu(2) * r3 * a1.transpose() - c * r2 * a1.transpose() +
                        mu(0) * r3 * eta_w1) * inv_l;
  const Matrix3d hw2 = (-mu(2) * r3 * a2.transpose() - c * r2 * a2.transpose() +
                        mu(0) * r3 * eta_w2) * inv_l;
  k.block<3, 3>(0, 0) -= hu;
  k.block<3, 3>(0, 3) -= hw1;
  k.block<3, 3>(0, 6) += hu;
  k.block<3, 3>(0, 9) -= hw2;
  k.block<3, 3>(6, 0) += hu;
  k.block<3, 3>(6, 3) += hw1;
  k.block<3, 3>(6, 6) -= hu;
  k.block<3, 3>(6, 9) += hw2;
  //    Spin rows of node i (q_i, v_i = q_i x r3, s_i = Rr m_i):
  //      S(s_i) W + mu_x / 2 ((-S(r3) dq_i + S(q_i) dr3) / q_y - v_i dq_y / q_y^2).
  const Vector3d qn[2] = {q1, q2}, sn[2] = {s1, s2};
  const Matrix3d sr3 = Skew(r3);
  const double hm = 0.5 * mu(0);
  for (int i = 0; i < 2; ++i) {
    const Vector3d& qi = qn[i];
    const Vector3d& si = sn[i];
    const Vector3d vi = qi.cross(r3);
    const Vector3d qi_r2 = qi.cross(r2);
    //      u1 block (u2: minus).
    const Matrix3d pu = Skew(si) * w0 +
                        hm * (qi.cross(c0v) * r3.transpose() / qy - vi * qy_u * iqy2);
    //      w1 and w2 blocks.
    Matrix3d pw1 = si.cross(r1) * a1.transpose() +
                   hm * (-qi_r2 * a1.transpose() / qy - vi * qy_w1 * iqy2);
    Matrix3d pw2 = si.cross(r1) * a2.transpose() +
                   hm * (-qi_r2 * a2.transpose() / qy - vi * qy_w2 * iqy2);
    (i == 0 ? pw1 : pw2) += (hm / qy) * (sr3 * Skew(qi));
    const int row = 3 + 6 * i;
    k.block<3, 3>(row, 0) -= pu;
    k.block<3, 3>(row, 3) -= pw1;
    k.block<3, 3>(row, 6) += pu;
    k.block<3, 3>(row, 9) -= pw2;
  }
}

}  // namespace

void CorotationalElementForce(const Vector3d& chord, double stretch, const Matrix3d& rg1,
                              const Matrix3d& rg2, const Matrix3d& r0, double ka,
                              const Matrix6d& krot, Vector12d* force, Matrix12d* tangent) {
  Kinematics k;
  ElementKinematicsAndForce(chord, stretch, rg1, rg2, r0, ka, krot, &k, force);
  if (tangent != nullptr) ElementTangent(k, ka, krot, tangent);
}

Status CorotationalRod::Create(const RodModel& model, CorotationalRod* out) {
  if (!model.torsion) {
    return Status::Error("the co-rotational rod needs the 12-DOF element (\"torsion\" on)");
  }
  out->model_ = model;
  out->elements_.resize(model.num_elements);
  for (int e = 0; e < model.num_elements; ++e) {
    const ElementSection& s = model.element_section[e];
    const double l = model.element_length_m[e];
    const double ei_y = model.youngs_modulus_pa * s.iy_m4, ei_z = model.youngs_modulus_pa * s.iz_m4;
    const double gj = model.shear_modulus_pa * s.j_m4;
    ElementStiffness& k = out->elements_[e];
    k.axial = model.youngs_modulus_pa * s.area_m2 / l;
    // End rotations of a beam whose chord is the frame axis: torsion GJ/L [1 -1; -1 1],
    // bending EI/L [4 2; 2 4] about local y and z.
    k.rotational.setZero();
    k.rotational(0, 0) = k.rotational(3, 3) = gj / l;
    k.rotational(0, 3) = k.rotational(3, 0) = -gj / l;
    k.rotational(1, 1) = k.rotational(4, 4) = 4.0 * ei_y / l;
    k.rotational(1, 4) = k.rotational(4, 1) = 2.0 * ei_y / l;
    k.rotational(2, 2) = k.rotational(5, 5) = 4.0 * ei_z / l;
    k.rotational(2, 5) = k.rotational(5, 2) = 2.0 * ei_z / l;
  }
  // Norm of the unit-scaled rest stiffness, for the backward error.
  BlockTridiagonal<6> k0;
  internal::AssembleLinearStiffness<6>(model, Matrix3d::Identity(), &k0);
  out->norm_k_ = internal::ScaledNormInf<6>(k0, model.length_m);
  return Status::Ok();
}

CorotationalState CorotationalRod::MakeState() const {
  CorotationalState s;
  const int n = model_.num_elements;
  s.tangent.Resize(n);
  s.factor.Reserve(n);
  s.residual.setZero(6 * n);
  s.delta.setZero(6 * n);
  s.external.Resize(model_.num_nodes);
  s.chord.assign(n, Vector3d::UnitX());
  s.saved_displacement.assign(model_.num_nodes, Vector3d::Zero());
  s.chord_length.assign(n, 1.0);
  s.stretch.assign(n, 0.0);
  s.kinematics.assign(n, internal::CorotationalElementKinematics());
  s.saved_rotation.assign(model_.num_nodes, Eigen::Quaterniond::Identity());
  Reset(&s);
  return s;
}

void CorotationalRod::Reset(CorotationalState* s) const {
  s->position_m = model_.rest_position_m;
  s->displacement_m.assign(model_.num_nodes, Vector3d::Zero());
  s->rotation.assign(model_.num_nodes, Eigen::Quaterniond::Identity());
  s->factor_valid = false;
  s->iterations_since_factor = 0;
}

double CorotationalRod::Evaluate(const std::vector<LoadDef>& loads, double lambda, bool tangent,
                                 CorotationalState* s) const {
  const int n = model_.num_elements;
  // 1. External loads on the current chords (dead loads, consistent mapping).
  //    Chords from the rest chord plus the displacement difference, and the stretch as
  //    (2 d0.D + D.D) / (l + l0): l - l0 then keeps full relative precision however small the
  //    deformation, instead of carrying an absolute error EA * eps that swamps small loads.
  for (int e = 0; e < n; ++e) {
    const Vector3d d0 = model_.rest_position_m[e + 1] - model_.rest_position_m[e];
    const Vector3d dd = s->displacement_m[e + 1] - s->displacement_m[e];
    const Vector3d d = d0 + dd;
    const double l = d.norm();
    s->chord_length[e] = l;
    s->stretch[e] = (2.0 * d0.dot(dd) + dd.dot(dd)) / (l + model_.element_length_m[e]);
    s->chord[e] = d / l;
  }
  s->external.SetZero();
  AccumulateLoads(model_, loads, s->chord, lambda, &s->external);
  // 2. Internal forces (and tangent) element by element into the free DOFs of nodes 1..n.
  s->residual.setZero();
  s->clamp_force.setZero();
  if (tangent) s->tangent.SetZero();
  Vector12d fe;
  Matrix12d ke;
  for (int e = 0; e < n; ++e) {
    const Matrix3d rg1 = s->rotation[e].toRotationMatrix();
    const Matrix3d rg2 = s->rotation[e + 1].toRotationMatrix();
    internal::CorotationalElementKinematics& kin = s->kinematics[e];
    ElementKinematicsAndForce(s->chord[e] * s->chord_length[e], s->stretch[e], rg1, rg2,
                              model_.element_frame[e], elements_[e].axial, elements_[e].rotational,
                              &kin, &fe);
    if (tangent) ElementTangent(kin, elements_[e].axial, elements_[e].rotational, &ke);
    if (e == 0) {
      s->clamp_force += fe.head<6>();
    } else {
      s->residual.segment<6>(6 * (e - 1)) -= fe.head<6>();
    }
    s->residual.segment<6>(6 * e) -= fe.tail<6>();
    if (tangent) s->tangent.AddChainElement(e, ke);
  }
  // 3. Residual f_ext - f_int, in unit-scaled form (moment rows over the rod length), measured
  //    two ways. The returned force residual compares it with the applied load (and the clamp
  //    reaction that balances it): Newton iterates on it. The backward error compares it with
  //    ||K|| ||d|| + ||f|| as for the linear rod (K the rest stiffness, d the nodal displacements
  //    and rotation vectors): it stays at round-off where the force residual meets its floor (the
  //    element rotations are known to about eps absolute, which against a small load on a fine
  //    mesh grows like n^3).
  double rn = 0.0, fn = 0.0, dn = 0.0;
  const double len = model_.length_m, inv_l = 1.0 / len;
  for (int i = 1; i <= n; ++i) {
    for (int c = 0; c < 3; ++c) {
      const double f = s->external.force_n[i][c], mo = s->external.moment_nm[i][c];
      double& rf = s->residual[6 * (i - 1) + c];
      double& rm = s->residual[6 * (i - 1) + 3 + c];
      rf += f;
      rm += mo;
      rn = std::max({rn, std::abs(rf), inv_l * std::abs(rm)});
      fn = std::max({fn, std::abs(f), inv_l * std::abs(mo)});
    }
    dn = std::max({dn, s->displacement_m[i].cwiseAbs().maxCoeff(),
                   len * QuaternionAngle(s->rotation[i])});
  }
  const Vector3d rf0 = s->clamp_force.head<3>() - s->external.force_n[0];
  const Vector3d rm0 = s->clamp_force.tail<3>() - s->external.moment_nm[0];
  const double load = std::max({fn, rf0.cwiseAbs().maxCoeff(), inv_l * rm0.cwiseAbs().maxCoeff()});
  const double den = norm_k_ * dn + fn;
  s->backward_error = den > 0.0 ? rn / den : rn;
  if (!std::isfinite(rn) || !std::isfinite(load)) return std::numeric_limits<double>::infinity();
  return load > 0.0 ? rn / load : rn;
}

void CorotationalRod::AssembleTangent(CorotationalState* s) const {
  s->tangent.SetZero();
  Matrix12d ke;
  for (int e = 0; e < model_.num_elements; ++e) {
    ElementTangent(s->kinematics[e], elements_[e].axial, elements_[e].rotational, &ke);
    s->tangent.AddChainElement(e, ke);
  }
}

void CorotationalRod::ApplyStep(double alpha, CorotationalState* s) const {
  // Positions add; rotations compose with the spin on the left (spatial spin).
  for (int i = 1; i < model_.num_nodes; ++i) {
    s->displacement_m[i] = s->saved_displacement[i] + alpha * s->delta.segment<3>(6 * (i - 1));
    s->position_m[i] = model_.rest_position_m[i] + s->displacement_m[i];
    const Eigen::Quaterniond dq =
        QuaternionFromRotationVector(alpha * s->delta.segment<3>(6 * (i - 1) + 3));
    s->rotation[i] = (dq * s->saved_rotation[i]).normalized();
  }
}

IterationReport CorotationalRod::Iterate(const std::vector<LoadDef>& loads, double lambda,
                                         bool refactor, CorotationalState* s,
                                         bool line_search) const {
  const bool need = refactor || !s->factor_valid;
  const double residual = Evaluate(loads, lambda, need, s);
  return Step(loads, lambda, need, residual, s, line_search);
}

IterationReport CorotationalRod::SolveAndUpdate(bool refactor, double residual,
                                                CorotationalState* s,
                                                double max_rotation_rad,
                                                double max_translation_m) const {
  static const std::vector<LoadDef> kNoLoads;  // the line search, the only user of loads, is off
  return Step(kNoLoads, 1.0, refactor || !s->factor_valid, residual, s, false, max_rotation_rad,
              max_translation_m);
}

IterationReport CorotationalRod::Step(const std::vector<LoadDef>& loads, double lambda,
                                      bool refactor, double residual, CorotationalState* s,
                                      bool line_search, double max_rotation_rad,
                                      double max_translation_m) const {
  IterationReport rep;
  rep.residual = residual;
  if (!std::isfinite(rep.residual)) {
    rep.ok = false;
    return rep;
  }
  // 1. Factor the tangent when asked (Evaluate() assembled it).
  if (refactor) {
    s->factor_valid = s->factor.Factor(s->tangent);
    s->iterations_since_factor = 0;
    rep.refactored = true;
    if (!s->factor_valid) {
      rep.ok = false;
      return rep;
    }
  }
  // 2. Newton (or modified Newton) step: K_t delta = f_ext - f_int.
  s->factor.Solve(s->residual, &s->delta);
  if (!s->delta.allFinite()) {
    rep.ok = false;
    return rep;
  }
  ++s->iterations_since_factor;
  // 3. Update with a slope line search (Crisfield 1991, sec. 9.3): the work of the residual along
  //    the step, s(alpha) = delta . r(alpha), vanishes at the energy minimum along the step. Accept
  //    alpha when |s(alpha)| <= 0.8 |s(0)|, else regula falsi on s. A residual-norm search is
  //    no good here: the stiff axial terms dominate the norm and reject good Newton steps.
  for (int i = 0; i < model_.num_nodes; ++i) {
    s->saved_displacement[i] = s->displacement_m[i];
    s->saved_rotation[i] = s->rotation[i];
  }
  const double s0 = s->delta.dot(s->residual);
  double alpha = 1.0;
  // Step limit: the largest nodal spin increment at most max_rotation_rad (see the header).
  double max_spin = 0.0, max_move = 0.0;
  for (int i = 1; i < model_.num_nodes; ++i) {
    max_spin = std::max(max_spin, s->delta.segment<3>(6 * (i - 1) + 3).norm());
    max_move = std::max(max_move, s->delta.segment<3>(6 * (i - 1)).norm());
  }
  if (max_spin > max_rotation_rad) alpha = max_rotation_rad / max_spin;
  if (max_move * alpha > max_translation_m) alpha = max_translation_m / max_move;
  ApplyStep(alpha, s);
  // The full step is kept when it lowers the backward error (the usual case near a solution).
  if (line_search && s0 > 0.0 && !(Evaluate(loads, lambda, false, s) <= rep.residual)) {
    double lo = 0.0, s_lo = s0;  // bracket [lo, alpha] with s(lo) > 0
    for (int k = 0; k < 6; ++k) {
      if (k > 0) Evaluate(loads, lambda, false, s);
      const double sa = s->delta.dot(s->residual);
      if (!std::isfinite(sa)) {
        alpha = 0.5 * (lo + alpha);
      } else if (std::abs(sa) <= 0.8 * s0) {
        break;
      } else if (sa > 0.0) {
        if (alpha >= 1.0) break;  // still descending at the full step: take it
        lo = alpha;
        s_lo = sa;
        alpha = std::min(1.0, 2.0 * alpha);
      } else {
        alpha = lo + (alpha - lo) * s_lo / (s_lo - sa);
      }
      alpha = std::clamp(alpha, 0.05, 1.0);
      ApplyStep(alpha, s);
    }
  }
  rep.step_length = alpha;
  return rep;
}

Status CorotationalRod::Solve(const std::vector<LoadDef>& loads, const CorotationalOptions& o,
                              const Pose& handle, CorotationalState* s, RodSolution* out) const {
  if (o.load_steps < 1 || o.max_iterations < 1 || o.tangent_reuse < 1 || !(o.tolerance > 0.0)) {
    return Status::Error(
        "co-rotational options: load_steps, max_iterations and tangent_reuse must be >= 1 and "
        "tolerance > 0");
  }
  Reset(s);
  out->Resize(model_.num_nodes);
  const int nn = model_.num_nodes;
  const double initial_step = 1.0 / o.load_steps;
  double lambda = 0.0, step = initial_step, last_step = 0.0;
  int bisections = 0, iterations = 0, factorizations = 0, accepted = 0;
  double residual = 0.0;
  // Converged state of the last increment, and the increment before it (for the predictor).
  auto saved_u = s->displacement_m;
  auto saved_q = s->rotation;
  std::vector<Vector3d> last_du(nn, Vector3d::Zero()), last_dw(nn, Vector3d::Zero());
  // Iterations per increment: modified Newton converges linearly, so it gets k times more.
  const int budget = o.max_iterations * o.tangent_reuse;
  while (lambda < 1.0) {
    const double target = std::min(1.0, lambda + step);
    // 1. Secant predictor: repeat the last converged increment, scaled to this one. It starts
    //    Newton near the new equilibrium instead of at the old one, where the linearised step
    //    stretches the elements of a fine mesh and Newton wanders.
    if (accepted > 0 && last_step > 0.0) {
      const double ratio = (target - lambda) / last_step;
      for (int i = 1; i < nn; ++i) {
        s->displacement_m[i] = saved_u[i] + ratio * last_du[i];
        s->position_m[i] = model_.rest_position_m[i] + s->displacement_m[i];
        s->rotation[i] = (QuaternionFromRotationVector(ratio * last_dw[i]) * saved_q[i]).normalized();
      }
    }
    // 2. Newton iterations at this load level.
    bool converged = false;
    double previous = std::numeric_limits<double>::infinity();
    s->factor_valid = false;  // a new increment starts with a fresh tangent
    for (int it = 0; it <= budget; ++it) {
      const bool refactor = !s->factor_valid || s->iterations_since_factor >= o.tangent_reuse;
      // One evaluation serves both the convergence test and, when not converged, the step.
      const double rho = Evaluate(loads, target, refactor, s);
      if (!std::isfinite(rho)) break;
      // Converged, or stalled at the round-off floor after a fresh tangent with the backward
      // error at round-off.
      if (rho <= o.tolerance ||
          (refactor && rho >= 0.5 * previous && s->backward_error <= kAcceptFloor)) {
        residual = s->backward_error;
        converged = true;
        break;
      }
      if (it == budget) break;
      const IterationReport rep = Step(loads, target, refactor, rho, s, o.line_search);
      ++iterations;
      if (rep.refactored) ++factorizations;
      if (!rep.ok) break;
      previous = rho;
    }
    if (converged) {
      for (int i = 1; i < nn; ++i) {
        last_du[i] = s->displacement_m[i] - saved_u[i];
        last_dw[i] = LogSO3((s->rotation[i] * saved_q[i].conjugate()).toRotationMatrix());
      }
      last_step = target - lambda;
      lambda = target;
      ++accepted;
      saved_u = s->displacement_m;
      saved_q = s->rotation;
      step = std::min(initial_step, 2.0 * step);  // recover after a bisection
    } else {
      for (int i = 0; i < nn; ++i) {
        s->displacement_m[i] = saved_u[i];
        s->position_m[i] = model_.rest_position_m[i] + saved_u[i];
        s->rotation[i] = saved_q[i];
      }
      s->factor_valid = false;
      step *= 0.5;
      if (++bisections > o.max_bisections) {
        return Status::Error(
            "co-rotational solve did not converge at load factor " + std::to_string(lambda) +
            " after " + std::to_string(bisections - 1) +
            " bisections (raise \"load_steps\", or use fewer elements: the round-off floor of "
            "the co-rotational residual grows with the element count, see docs/ACCURACY.md)");
      }
    }
  }
  Fill(*s, handle, out);
  out->iterations = iterations;
  out->load_steps = accepted;
  out->factorizations = factorizations;
  out->residual = residual;
  // Condition estimate of the symmetric part of the final tangent (when positive definite).
  Evaluate(loads, 1.0, true, s);
  BlockTridiagonal<6> sym = s->tangent;
  for (int i = 0; i < sym.num_blocks(); ++i) {
    sym.diag(i) = 0.5 * (sym.diag(i) + sym.diag(i).transpose()).eval();
    if (i + 1 < sym.num_blocks()) {
      sym.lower(i) = 0.5 * (sym.lower(i) + sym.upper(i).transpose()).eval();
      sym.upper(i) = sym.lower(i).transpose();
    }
  }
  BlockCholesky<6> chol;
  chol.Reserve(sym.num_blocks());
  out->condition_estimate = chol.Factor(sym) ? chol.ConditionEstimate(sym) : -1.0;
  return Status::Ok();
}

void CorotationalRod::Fill(const CorotationalState& s, const Pose& handle, RodSolution* out) const {
  const int nn = model_.num_nodes;
  for (int i = 0; i < nn; ++i) {
    out->node_position_m[i] = handle.position_m + handle.rotation * s.position_m[i];
    out->node_rotation[i] =
        handle.rotation * s.rotation[i].toRotationMatrix() * model_.node_frame[i];
  }
  out->tip_position_m = out->node_position_m[nn - 1];
  out->tip_displacement_m =
      handle.rotation * s.displacement_m[nn - 1];
  out->tip_rotation_angle_rad = QuaternionAngle(s.rotation[nn - 1]);
  // Reaction: the clamp balances the internal force at node 0 less the loads applied there.
  const Vector3d rf = s.clamp_force.head<3>() - s.external.force_n[0];
  const Vector3d rm = s.clamp_force.tail<3>() - s.external.moment_nm[0];
  out->reaction_force_n = handle.rotation * rf;
  out->reaction_moment_nm = handle.rotation * rm;
}

}  // namespace pliant::core

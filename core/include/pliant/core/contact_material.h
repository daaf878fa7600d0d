#pragma once
/// \file contact_material.h
/// The contact material of a scene object: penalty spring-damper (seed eqs. 5-7, F = -K x - B v)
/// and Coulomb friction with static and dynamic coefficients (stick-slip).

#include "pliant/core/status.h"

namespace pliant::core {

/// Contact material of an object.
struct ContactMaterial {
  double stiffness_n_per_m = 1000.0;  ///< K (N/m), > 0.
  double damping_n_s_per_m = 0.0;     ///< B (N s/m), >= 0.
  double mu_static = 0.0;             ///< static friction coefficient, >= 0.
  double mu_dynamic = 0.0;            ///< dynamic friction coefficient, in [0, mu_static].
};

/// Checks a material: finite, K > 0, B >= 0, 0 <= mu_dynamic <= mu_static. The error names the field
/// and the rule.
Status ValidateContactMaterial(const ContactMaterial& material);

}  // namespace pliant::core

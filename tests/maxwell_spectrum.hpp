#pragma once
// The 7-mode Maxwell spectrum that the flow and report tests shift with WLF factors:
// relaxation times tau_k = 10^(k-3) s, moduli g_k = 1e5 tau_k^-0.3 Pa (k = 0..6).
#include <cmath>

namespace shearrev::test_data {

/// G'(w) (loss = false) or G''(w) (loss = true) [Pa] at angular frequency w [rad/s].
inline double maxwell_modulus(double w, bool loss) {
  double g = 0.0;
  for (int k = 0; k < 7; ++k) {
    const double tau = std::pow(10.0, k - 3.0), x = w * tau;
    g += 1e5 * std::pow(tau, -0.3) * (loss ? x : x * x) / (1.0 + x * x);
  }
  return g;
}
inline double maxwell_storage(double w) { return maxwell_modulus(w, false); }
inline double maxwell_loss(double w) { return maxwell_modulus(w, true); }

}  // namespace shearrev::test_data

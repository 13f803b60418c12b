# The default track (default.yaml) with an Euler-Bernoulli rail: no shear deformation and no
# rotary inertia. For comparison: about 7 % stiffer than the Timoshenko rail at low frequency
# and increasingly wrong above ~1 kHz (docs/track.md). The Timoshenko-only rail keys
# (shear_modulus, area, shear_coefficient) are not accepted by this model.
#
# Sources as in default.yaml (Thompson, "Railway Noise and Vibration", 2009, ch. 3; UIC60).
model: euler_bernoulli
rail:
  youngs_modulus: 210.0e+9     # Pa
  mass_per_length: 60.2        # kg/m, UIC60
  second_moment: 3.04e-5       # m^4, vertical bending
  loss_factor: 0.02            # -
pad:
  stiffness: 300.0e+6          # N/m per rail seat
  loss_factor: 0.25            # -
sleeper:
  mass: 162.0                  # kg per rail end
  spacing: 0.6                 # m
ballast:
  stiffness: 50.0e+6           # N/m per sleeper end
  loss_factor: 1.0             # -

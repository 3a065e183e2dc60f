"""Physical constants the defaults are built from (SI units)."""

#: Density of air at room temperature, ρ (kg/m³) (model-defaults: ρ = 1.2 kg/m³).
AIR_DENSITY_KG_M3 = 1.2
#: Dynamic viscosity of air, μ (Pa·s) (model-defaults: μ = 1.8e-5 Pa·s).
AIR_VISCOSITY_PA_S = 1.8e-5
#: Speed of sound in air at 20 °C, c (m/s).
SOUND_SPEED_AIR_M_S = 343.0

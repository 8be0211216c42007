# Colour gains (paper 2.1.2): multipliers of the R, G, B channels, dimensionless, range [0.05, 20].
# Replace with the output of `eyeinhand calibrate-gains IMAGE --roi x,y,w,h` taken of a grey reference.
gain_r: 1.0
gain_g: 1.0
gain_b: 1.0

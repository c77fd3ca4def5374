# Look-up table lambda -> (k1*, k2*) of bspline_pnp: the paper's Table 2 (Li, Huang and
# Chetwynd 2018, Eq. 23), eta = 0.5, w_a = w_j = 0.5.
#
# The paper does not state the range of lambda it fitted. The domain below is where the
# paper's cubic agrees with bspline_pnp's own optimizer (bspline-pnp optimize, 0.5-steps of
# lambda from 2 to 60): |dk1| <= 0.01, |dk2| <= 0.02 and a loss of F of at most 1 %. Below
# lambda = 5 k1 departs by more than 0.01 (-0.016 at 4); above 42.5 the loss of F passes 1 %
# (1.9 % at 44, 3.8 % at 46) and k2 turns negative near 53. `bspline-pnp reproduce` prints
# the comparison again.
format: bspline_pnp.lut/1
source: paper
eta: 0.5
w_a: 0.5
w_j: 0.5
lambda_min: 5.0
lambda_max: 42.0
g1: [0.579, -1.99e-2, 5.09e-4, -4.91e-6]
g2: [0.218, -1.09e-2, 4.15e-4, -5.41e-6]

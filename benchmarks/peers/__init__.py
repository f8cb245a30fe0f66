"""The scripts a user would write instead of ``statics.torque_budget``: the same
budget (min-norm contact forces, joint torques, payload capacity) from the same
inputs, with Pinocchio + cvxpy (:mod:`.cvxpy_script`) or with Drake
(:mod:`.drake_script`, optional). :mod:`.script` holds what they share: the inputs
of one configuration, the design cones, the answer and how it is compared."""

"""fuzzylite's names (FLL, and its FCL and FIS dialects build on them) mapped to ours."""

from __future__ import annotations

__all__ = ["ACTIVATIONS", "DEFUZZIFIERS", "FAMILIES", "SNORMS", "TNORMS"]

FAMILIES: dict[str, tuple[str, tuple[str, ...]]] = {
    "Triangle": ("triangle", ("a", "b", "c")),
    "Trapezoid": ("trapezoid", ("a", "b", "c", "d")),
    "Rectangle": ("rectangle", ("start", "end")),
    "Gaussian": ("gaussian", ("mean", "sigma")),
    "GaussianProduct": ("gaussian_product", ("mean_a", "sigma_a", "mean_b", "sigma_b")),
    "Bell": ("bell", ("center", "width", "slope")),
    "PiShape": ("pi_shape", ("a", "b", "c", "d")),
    "Ramp": ("ramp", ("start", "end")),
    "SShape": ("s_shape", ("start", "end")),
    "ZShape": ("z_shape", ("start", "end")),
    "Sigmoid": ("sigmoid", ("center", "slope")),
    "SigmoidDifference": ("sigmoid_difference", ("left", "rising", "falling", "right")),
    "SigmoidProduct": ("sigmoid_product", ("left", "rising", "falling", "right")),
    "Spike": ("spike", ("center", "width")),
    "Cosine": ("cosine", ("center", "width")),
    "Concave": ("concave", ("inflection", "end")),
    "Binary": ("binary", ("start", "direction")),
    "Arc": ("arc", ("start", "end")),
    "SemiEllipse": ("semi_ellipse", ("start", "end")),
    "Constant": ("constant", ("value",)),
    "Discrete": ("points", ()),
    "Linear": ("linear", ()),
    "Function": ("function", ()),
}
"""FLL term name -> (our ``type``, parameter fields in FLL order; height may follow)."""

TNORMS = {
    "Minimum": "min",
    "AlgebraicProduct": "product",
    "BoundedDifference": "bounded_difference",
    "DrasticProduct": "drastic_product",
    "EinsteinProduct": "einstein_product",
    "HamacherProduct": "hamacher_product",
    "NilpotentMinimum": "nilpotent_min",
}
SNORMS = {
    "Maximum": "max",
    "AlgebraicSum": "probabilistic_sum",
    "BoundedSum": "bounded_sum",
    "DrasticSum": "drastic_sum",
    "EinsteinSum": "einstein_sum",
    "HamacherSum": "hamacher_sum",
    "NilpotentMaximum": "nilpotent_max",
    "NormalizedSum": "normalized_sum",
    "UnboundedSum": "unbounded_sum",
}
DEFUZZIFIERS = {
    "Centroid": "centroid",
    "Bisector": "bisector",
    "MeanOfMaximum": "mom",
    "SmallestOfMaximum": "som",
    "LargestOfMaximum": "lom",
    "WeightedAverage": "weighted_average",
    "WeightedSum": "weighted_sum",
}
ACTIVATIONS = {
    "General": "general",
    "First": "first",
    "Last": "last",
    "Highest": "highest",
    "Lowest": "lowest",
    "Proportional": "proportional",
    "Threshold": "threshold",
}

"""Body-shape model: parts of a robot, the perturbation delta, and the edited MuJoCo model."""

from torchrl_abs.morphology.body import BodyModel, BuiltBody, Part, body_model
from torchrl_abs.morphology.diagnostics import asymmetry, com_shift, paired_parts
from torchrl_abs.morphology.export import spec_to_xml
from torchrl_abs.morphology.space import ATTACKS, BodyShapeSpace

__all__ = [
    "ATTACKS",
    "BodyModel",
    "BodyShapeSpace",
    "BuiltBody",
    "Part",
    "asymmetry",
    "body_model",
    "com_shift",
    "paired_parts",
    "spec_to_xml",
]

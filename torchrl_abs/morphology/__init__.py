"""Body-shape model: parts of a robot, the perturbation delta, and the edited MuJoCo model.

=====================  =====================================================================
:mod:`.base`           :class:`Part`, :class:`BuiltBody`, the :class:`ShapeModel` protocol
:mod:`.body`           :class:`BodyModel`: robots made of capsules, cylinders and spheres
:mod:`.links`          :class:`~.links.LinkBodyModel`: robots made of mesh links
:mod:`.models`         :func:`body_model`: the right model of a robot, cached
:mod:`.space`          :class:`BodyShapeSpace`: the eps box of one attack over those parts
:mod:`.export`         the edited body as a standalone MJCF
=====================  =====================================================================
"""

from torchrl_abs.morphology.base import BuiltBody, Part, ShapeModel
from torchrl_abs.morphology.body import BodyModel
from torchrl_abs.morphology.diagnostics import asymmetry, com_shift, paired_parts
from torchrl_abs.morphology.export import spec_to_xml
from torchrl_abs.morphology.models import body_model, make_body_model
from torchrl_abs.morphology.space import ATTACKS, BodyShapeSpace

__all__ = [
    "ATTACKS",
    "BodyModel",
    "BodyShapeSpace",
    "BuiltBody",
    "Part",
    "ShapeModel",
    "asymmetry",
    "body_model",
    "com_shift",
    "make_body_model",
    "paired_parts",
    "spec_to_xml",
]

import math

import pytest

from sttlog.errors import InputError
from sttlog.model import VehicleModel


def test_derived_constants_match_the_paper_example():
    m = VehicleModel(airspeed=10.0, a_psi=1.0, a_beta=-1.0, delta_max=math.pi / 18)
    assert m.rho == pytest.approx(10.0 / (math.pi / 18))
    assert m.beta_hat == pytest.approx(math.pi / 18)
    assert m.kink == pytest.approx(-math.pi / 18)


def test_kink_follows_the_sign_of_a_psi():
    m = VehicleModel(airspeed=10.0, a_psi=-2.0, a_beta=-1.0, delta_max=0.1)
    # clockwise turn needs delta_r < 0 when a_psi < 0
    assert m.delta_for_turn(+1) == pytest.approx(-0.1)
    assert m.kink == pytest.approx(0.1)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(airspeed=0.0, a_psi=1, a_beta=0, delta_max=0.1), "airspeed"),
        (dict(airspeed=10, a_psi=0.0, a_beta=0, delta_max=0.1), "a_psi"),
        (dict(airspeed=10, a_psi=1, a_beta=0, delta_max=-0.1), "delta_max"),
        (dict(airspeed=float("nan"), a_psi=1, a_beta=0, delta_max=0.1), "finite"),
    ],
)
def test_invalid_models_are_refused_with_a_named_reason(kwargs, match):
    with pytest.raises(InputError, match=match):
        VehicleModel(**kwargs)

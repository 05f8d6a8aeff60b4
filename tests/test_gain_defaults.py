"""The controller's built-in gain defaults are the paper's, and the descriptions say so."""
import numpy as np
import pytest

from gimbal_control.laws.settings import (LAW_SCHEMA, PAPER_DEFAULT_GAINS, gain_file,
                                          read_parameter_file)


@pytest.mark.parametrize('name', PAPER_DEFAULT_GAINS)
def test_built_in_gain_defaults_are_the_paper_values(name):
    description, default = LAW_SCHEMA[name].description, LAW_SCHEMA[name].default
    assert "built-in default: the paper's section 6 value" in description
    assert 'gains_tuned.yaml' in description
    if name == 'adaptive.km':
        # The paper prints K_m = 0.01 I; gains_paper.yaml also freezes (.inf) the parameters
        # its reference cannot excite, so the file and the built-in default differ there.
        assert default == [0.01] * len(default)
        return
    paper = read_parameter_file(gain_file('paper'))
    np.testing.assert_array_equal(np.asarray(default, float), np.asarray(paper[name], float))

"""The docstring examples of the model zoo run as written."""

import doctest

import pytest

from hybrid.models import dual_task, ops, pointnet, pointnet2


@pytest.mark.parametrize("module", [ops, pointnet, pointnet2, dual_task],
                         ids=lambda m: m.__name__)
def test_docstring_examples(module):
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0

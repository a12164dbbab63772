"""The byte-level mask ops equal the bool ops they replace (learning/bool_ops.py)."""
import pytest

torch = pytest.importorskip("torch")

from coroute_ros.learning.bool_ops import additive_mask, any_rows, count_rows  # noqa: E402


@pytest.mark.parametrize("shape, p", [((7, 13), 0.3), ((5, 1), 0.5), ((4, 9), 0.0), ((3, 6), 1.0), ((6, 0), 0.5)])
def test_equal_to_the_bool_ops(shape, p):
    g = torch.Generator().manual_seed(shape[0] * 31 + shape[1])
    mask = torch.rand(shape, generator=g) < p
    mask[0] = False  # a row with nothing allowed
    for m in (mask, mask[:, ::2], mask.t().contiguous().t()):  # also strided views
        assert torch.equal(any_rows(m), m.any(1))
        assert torch.equal(any_rows(m, keepdim=True), m.any(1, keepdim=True))
        assert torch.equal(count_rows(m), m.sum(1).to(torch.int32))
        x = torch.randn(m.shape, generator=g)
        assert torch.equal(x + additive_mask(m, x.dtype), x.masked_fill(~m, float("-inf")))

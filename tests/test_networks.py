import torch

from rewdecomp import MultiHeadCritic, MultiHeadValue


def test_critic_shapes_and_paper_layout():
    critic = MultiHeadCritic(
        69, 10, 6, state_hidden=(128,), action_hidden=(128,), shared_hidden=(256,)
    )
    q = critic(torch.randn(5, 69), torch.randn(5, 10))
    assert q.shape == (5, 6)
    # Paper: (69,128) and (10,128) branches, concat 256 -> (256,256) -> (256,6).
    shapes = [tuple(p.shape) for p in critic.parameters() if p.ndim == 2]
    assert shapes == [(128, 69), (128, 10), (256, 256), (6, 256)]


def test_k1_critic_is_an_ordinary_concat_critic():
    critic = MultiHeadCritic(11, 3, 1, shared_hidden=(256, 256))
    shapes = [tuple(p.shape) for p in critic.parameters() if p.ndim == 2]
    assert shapes == [(256, 14), (256, 256), (1, 256)]
    assert critic(torch.randn(4, 11), torch.randn(4, 3)).shape == (4, 1)


def test_heads_share_lower_layers_and_own_their_last_layer():
    critic = MultiHeadCritic(4, 2, 3, shared_hidden=(8,))
    obs, act = torch.randn(6, 4), torch.randn(6, 2)
    critic(obs, act)[:, 1].sum().backward()
    head_grad = critic.heads.weight.grad
    assert torch.all(head_grad[[0, 2]] == 0) and head_grad[1].abs().sum() > 0
    assert critic.shared[0].weight.grad.abs().sum() > 0


def test_value_shapes():
    value = MultiHeadValue(17, 3, hidden=(64, 64))
    assert value(torch.randn(7, 17)).shape == (7, 3)
    assert MultiHeadValue(17, 1)(torch.randn(2, 17)).shape == (2, 1)

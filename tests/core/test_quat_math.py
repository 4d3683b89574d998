"""Quaternion helpers: the shortest rotation between two vectors."""

import torch

from legged_lab.utils.math import quat_align, quat_rotate, quat_rotate_inverse


def test_quat_align_takes_a_onto_b_with_the_shortest_rotation():
    gen = torch.Generator().manual_seed(0)
    a = torch.nn.functional.normalize(torch.randn(256, 3, generator=gen), dim=-1)
    b = torch.nn.functional.normalize(torch.randn(256, 3, generator=gen), dim=-1)
    q = quat_align(a, b)
    assert torch.allclose(q.norm(dim=-1), torch.ones(256), atol=1e-6)
    assert torch.allclose(quat_rotate(q, a), b, atol=1e-5)
    # Shortest: the rotation angle is the angle between the vectors.
    angle = 2 * torch.atan2(q[:, 1:].norm(dim=-1), q[:, 0])
    assert torch.allclose(angle, torch.acos((a * b).sum(-1).clamp(-1, 1)), atol=1e-4)


def test_quat_align_identity_and_opposite_vectors():
    a = torch.tensor([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, 0.6, 0.8]])
    assert torch.allclose(quat_align(a, a), torch.tensor([1.0, 0.0, 0.0, 0.0]).expand(3, 4), atol=1e-7)
    q = quat_align(a, -a)
    assert torch.isfinite(q).all()
    assert torch.allclose(quat_rotate(q, a), -a, atol=1e-6)
    # Gravity use: the base orientation whose body-frame gravity is g_b.
    g_b = torch.nn.functional.normalize(torch.tensor([[0.2, -0.1, -0.97]]), dim=-1)
    q = quat_align(g_b, torch.tensor([[0.0, 0.0, -1.0]]))
    assert torch.allclose(quat_rotate_inverse(q, torch.tensor([[0.0, 0.0, -1.0]])), g_b, atol=1e-6)

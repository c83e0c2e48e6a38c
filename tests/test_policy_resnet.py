"""ResNet-18 backbone: torchvision's names, frozen batch norm, loading a local checkpoint file."""

import pytest
import torch

from dabi_exp.policy import BiActLightningModule, ResNet18
from dabi_exp.policy.resnet import IGNORED_TORCHVISION_KEYS, FrozenBatchNorm2d

# torchvision.models.resnet18().state_dict(): 122 entries (key, shape), in order. Batch-norm
# entries include the running statistics and num_batches_tracked (0-d). The last two (fc.weight,
# fc.bias: the ImageNet classifier) are not built by our backbone (it stops at layer4) and are
# ignored when loading, so ResNet18().state_dict() must equal the first 120 entries exactly.
TORCHVISION_RESNET18_KEYS = [
    ('conv1.weight', (64, 3, 7, 7)),
    ('bn1.weight', (64,)),
    ('bn1.bias', (64,)),
    ('bn1.running_mean', (64,)),
    ('bn1.running_var', (64,)),
    ('bn1.num_batches_tracked', ()),
    ('layer1.0.conv1.weight', (64, 64, 3, 3)),
    ('layer1.0.bn1.weight', (64,)),
    ('layer1.0.bn1.bias', (64,)),
    ('layer1.0.bn1.running_mean', (64,)),
    ('layer1.0.bn1.running_var', (64,)),
    ('layer1.0.bn1.num_batches_tracked', ()),
    ('layer1.0.conv2.weight', (64, 64, 3, 3)),
    ('layer1.0.bn2.weight', (64,)),
    ('layer1.0.bn2.bias', (64,)),
    ('layer1.0.bn2.running_mean', (64,)),
    ('layer1.0.bn2.running_var', (64,)),
    ('layer1.0.bn2.num_batches_tracked', ()),
    ('layer1.1.conv1.weight', (64, 64, 3, 3)),
    ('layer1.1.bn1.weight', (64,)),
    ('layer1.1.bn1.bias', (64,)),
    ('layer1.1.bn1.running_mean', (64,)),
    ('layer1.1.bn1.running_var', (64,)),
    ('layer1.1.bn1.num_batches_tracked', ()),
    ('layer1.1.conv2.weight', (64, 64, 3, 3)),
    ('layer1.1.bn2.weight', (64,)),
    ('layer1.1.bn2.bias', (64,)),
    ('layer1.1.bn2.running_mean', (64,)),
    ('layer1.1.bn2.running_var', (64,)),
    ('layer1.1.bn2.num_batches_tracked', ()),
    ('layer2.0.conv1.weight', (128, 64, 3, 3)),
    ('layer2.0.bn1.weight', (128,)),
    ('layer2.0.bn1.bias', (128,)),
    ('layer2.0.bn1.running_mean', (128,)),
    ('layer2.0.bn1.running_var', (128,)),
    ('layer2.0.bn1.num_batches_tracked', ()),
    ('layer2.0.conv2.weight', (128, 128, 3, 3)),
    ('layer2.0.bn2.weight', (128,)),
    ('layer2.0.bn2.bias', (128,)),
    ('layer2.0.bn2.running_mean', (128,)),
    ('layer2.0.bn2.running_var', (128,)),
    ('layer2.0.bn2.num_batches_tracked', ()),
    ('layer2.0.downsample.0.weight', (128, 64, 1, 1)),
    ('layer2.0.downsample.1.weight', (128,)),
    ('layer2.0.downsample.1.bias', (128,)),
    ('layer2.0.downsample.1.running_mean', (128,)),
    ('layer2.0.downsample.1.running_var', (128,)),
    ('layer2.0.downsample.1.num_batches_tracked', ()),
    ('layer2.1.conv1.weight', (128, 128, 3, 3)),
    ('layer2.1.bn1.weight', (128,)),
    ('layer2.1.bn1.bias', (128,)),
    ('layer2.1.bn1.running_mean', (128,)),
    ('layer2.1.bn1.running_var', (128,)),
    ('layer2.1.bn1.num_batches_tracked', ()),
    ('layer2.1.conv2.weight', (128, 128, 3, 3)),
    ('layer2.1.bn2.weight', (128,)),
    ('layer2.1.bn2.bias', (128,)),
    ('layer2.1.bn2.running_mean', (128,)),
    ('layer2.1.bn2.running_var', (128,)),
    ('layer2.1.bn2.num_batches_tracked', ()),
    ('layer3.0.conv1.weight', (256, 128, 3, 3)),
    ('layer3.0.bn1.weight', (256,)),
    ('layer3.0.bn1.bias', (256,)),
    ('layer3.0.bn1.running_mean', (256,)),
    ('layer3.0.bn1.running_var', (256,)),
    ('layer3.0.bn1.num_batches_tracked', ()),
    ('layer3.0.conv2.weight', (256, 256, 3, 3)),
    ('layer3.0.bn2.weight', (256,)),
    ('layer3.0.bn2.bias', (256,)),
    ('layer3.0.bn2.running_mean', (256,)),
    ('layer3.0.bn2.running_var', (256,)),
    ('layer3.0.bn2.num_batches_tracked', ()),
    ('layer3.0.downsample.0.weight', (256, 128, 1, 1)),
    ('layer3.0.downsample.1.weight', (256,)),
    ('layer3.0.downsample.1.bias', (256,)),
    ('layer3.0.downsample.1.running_mean', (256,)),
    ('layer3.0.downsample.1.running_var', (256,)),
    ('layer3.0.downsample.1.num_batches_tracked', ()),
    ('layer3.1.conv1.weight', (256, 256, 3, 3)),
    ('layer3.1.bn1.weight', (256,)),
    ('layer3.1.bn1.bias', (256,)),
    ('layer3.1.bn1.running_mean', (256,)),
    ('layer3.1.bn1.running_var', (256,)),
    ('layer3.1.bn1.num_batches_tracked', ()),
    ('layer3.1.conv2.weight', (256, 256, 3, 3)),
    ('layer3.1.bn2.weight', (256,)),
    ('layer3.1.bn2.bias', (256,)),
    ('layer3.1.bn2.running_mean', (256,)),
    ('layer3.1.bn2.running_var', (256,)),
    ('layer3.1.bn2.num_batches_tracked', ()),
    ('layer4.0.conv1.weight', (512, 256, 3, 3)),
    ('layer4.0.bn1.weight', (512,)),
    ('layer4.0.bn1.bias', (512,)),
    ('layer4.0.bn1.running_mean', (512,)),
    ('layer4.0.bn1.running_var', (512,)),
    ('layer4.0.bn1.num_batches_tracked', ()),
    ('layer4.0.conv2.weight', (512, 512, 3, 3)),
    ('layer4.0.bn2.weight', (512,)),
    ('layer4.0.bn2.bias', (512,)),
    ('layer4.0.bn2.running_mean', (512,)),
    ('layer4.0.bn2.running_var', (512,)),
    ('layer4.0.bn2.num_batches_tracked', ()),
    ('layer4.0.downsample.0.weight', (512, 256, 1, 1)),
    ('layer4.0.downsample.1.weight', (512,)),
    ('layer4.0.downsample.1.bias', (512,)),
    ('layer4.0.downsample.1.running_mean', (512,)),
    ('layer4.0.downsample.1.running_var', (512,)),
    ('layer4.0.downsample.1.num_batches_tracked', ()),
    ('layer4.1.conv1.weight', (512, 512, 3, 3)),
    ('layer4.1.bn1.weight', (512,)),
    ('layer4.1.bn1.bias', (512,)),
    ('layer4.1.bn1.running_mean', (512,)),
    ('layer4.1.bn1.running_var', (512,)),
    ('layer4.1.bn1.num_batches_tracked', ()),
    ('layer4.1.conv2.weight', (512, 512, 3, 3)),
    ('layer4.1.bn2.weight', (512,)),
    ('layer4.1.bn2.bias', (512,)),
    ('layer4.1.bn2.running_mean', (512,)),
    ('layer4.1.bn2.running_var', (512,)),
    ('layer4.1.bn2.num_batches_tracked', ()),
    ('fc.weight', (1000, 512)),
    ('fc.bias', (1000,)),
]


def fake_torchvision_state_dict(seed: int = 0) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    out = {}
    for key, shape in TORCHVISION_RESNET18_KEYS:
        if key.endswith("num_batches_tracked"):
            out[key] = torch.tensor(7, dtype=torch.long)
        elif key.endswith("running_var"):
            out[key] = torch.rand(shape, generator=g) + 0.5
        else:
            out[key] = torch.randn(shape, generator=g) * 0.05
    return out


def test_expected_key_list_is_torchvision_sized():
    assert len(TORCHVISION_RESNET18_KEYS) == 122
    assert len({k for k, _ in TORCHVISION_RESNET18_KEYS}) == 122
    assert [k for k, _ in TORCHVISION_RESNET18_KEYS[-2:]] == list(IGNORED_TORCHVISION_KEYS)


def test_state_dict_keys_and_shapes_equal_torchvision():
    sd = ResNet18().state_dict()
    assert [(k, tuple(v.shape)) for k, v in sd.items()] == TORCHVISION_RESNET18_KEYS[:-2]


def test_batch_norm_is_frozen():
    net = ResNet18()
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in net.modules())
    n_frozen = sum(isinstance(m, FrozenBatchNorm2d) for m in net.modules())
    assert n_frozen == 20
    bn_param_names = [n for n, _ in net.named_parameters() if ".bn" in n or n.startswith("bn") or "downsample.1" in n]
    assert bn_param_names == []  # only conv weights train
    assert len(list(net.parameters())) == 20


def test_frozen_bn_matches_eval_batchnorm():
    bn = torch.nn.BatchNorm2d(4).eval()
    with torch.no_grad():
        bn.weight.uniform_(0.5, 2)
        bn.bias.uniform_(-1, 1)
        bn.running_mean.uniform_(-1, 1)
        bn.running_var.uniform_(0.5, 2)
    frozen = FrozenBatchNorm2d(4)
    frozen.load_state_dict(bn.state_dict())
    x = torch.randn(2, 4, 5, 5)
    torch.testing.assert_close(frozen(x), bn(x))


def test_output_is_layer4_feature_map():
    out = ResNet18()(torch.randn(1, 3, 96, 128))
    assert out.shape == (1, 512, 3, 4)


def test_load_fake_torchvision_file_by_path(tmp_path):
    sd = fake_torchvision_state_dict()
    path = tmp_path / "resnet18-fake.pth"
    torch.save(sd, path)
    net = ResNet18()
    net.load_torchvision_weights(path)
    own = net.state_dict()
    for key, _ in TORCHVISION_RESNET18_KEYS[:-2]:
        torch.testing.assert_close(own[key], sd[key])


def test_model_backbone_weights_config_loads_file(tmp_path):
    sd = fake_torchvision_state_dict(seed=3)
    path = tmp_path / "rn18.pth"
    torch.save({"state_dict": sd}, path)  # wrapped checkpoints are accepted too
    cfg = {'chunk_size': 3, 'hidden_dim': 32, 'dim_feedforward': 32, 'enc_layers': 1, 'dec_layers': 1, 'style_enc_layers': 1,
               'nheads': 4, 'backbone': {'name': "resnet18", 'weights': str(path)}}
    module = BiActLightningModule(cfg, ["a"], (32, 32))
    torch.testing.assert_close(module.model.backbone.layer4[1].conv2.weight, sd["layer4.1.conv2.weight"])


def test_missing_weights_file_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="model.backbone.weights"):
        ResNet18().load_torchvision_weights(tmp_path / "nope.pth")
    cfg = {'backbone': {'name': "resnet18", 'weights': str(tmp_path / "nope.pth")}}
    with pytest.raises(ValueError, match="model.backbone.weights"):
        BiActLightningModule(cfg, ["a"], (32, 32))


def test_mismatched_keys_are_a_clear_error(tmp_path):
    sd = fake_torchvision_state_dict()
    del sd["layer3.1.bn2.running_var"]
    sd["extra.weight"] = torch.zeros(1)
    path = tmp_path / "bad.pth"
    torch.save(sd, path)
    with pytest.raises(ValueError, match=r"layer3\.1\.bn2\.running_var.*extra\.weight"):
        ResNet18().load_torchvision_weights(path)


def test_wrong_shapes_and_garbage_files_are_clear_errors(tmp_path):
    sd = fake_torchvision_state_dict()
    sd["conv1.weight"] = torch.zeros(64, 3, 3, 3)
    torch.save(sd, tmp_path / "shape.pth")
    with pytest.raises(ValueError, match="conv1.weight"):
        ResNet18().load_torchvision_weights(tmp_path / "shape.pth")
    (tmp_path / "garbage.pth").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="cannot read"):
        ResNet18().load_torchvision_weights(tmp_path / "garbage.pth")

# Base of every augmenter that lays copies out inside one camera period: the window/ group's
# parameters (window/default.yaml). A method extends it with `defaults: [_windowed, _self_]` and
# adds its _target_ (a user's augmenter in their own config dir can do the same). Not a method
# itself: it has no _target_.
ratio: ${window.ratio}
copies: ${window.copies}
stride: ${window.stride}
extra: ${window.extra}

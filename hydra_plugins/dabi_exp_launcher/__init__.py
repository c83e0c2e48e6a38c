"""dabi_exp's Hydra launcher plugins (Hydra instantiates a launcher only from the ``hydra_plugins``
namespace); the code lives in ``dabi_exp.run``."""

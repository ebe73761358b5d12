"""Hydra discovers this module (namespace package ``hydra_plugins``) before composing.

DVC's Hydra integration (``dvc exp run -S ...``) composes ``conf/`` itself; importing this module
registers ippal's OmegaConf resolvers (``${ippal_iterations:...}``) and stores the typed schema tree
in Hydra's ConfigStore (:func:`ippal.schema.register`), so that DVC's composition and ``ippal compose``
give the same ``params.yaml``.
"""

from ippal.config.resolvers import register_resolvers
from ippal.schema import register

register_resolvers()
register()

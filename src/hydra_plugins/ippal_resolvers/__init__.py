"""Hydra discovers this module (namespace package ``hydra_plugins``) before composing.

DVC's Hydra integration (``dvc exp run -S ...``) composes ``conf/`` itself; importing this module
registers ippal's OmegaConf resolvers so that ``${ippal_iterations:...}`` resolves there too.
"""

from ippal.config.resolvers import register_resolvers

register_resolvers()

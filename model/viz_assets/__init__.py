"""The forecast view's page, script and style (``viz.html``, ``viz.js``, ``viz.css``): served at
``/viz`` by ``saml serve`` and inlined into one file by ``saml plot --html``."""

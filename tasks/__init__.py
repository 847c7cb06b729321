"""The task files shipped with stiffrl, as package data (``importlib.resources.files("stiffrl.tasks")``)."""

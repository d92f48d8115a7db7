# A 5 cm-wide, 8 cm-tall cylinder made with no file (the cylinder type of docs/how-to/own/my_components.py).
defaults:
  - /schema/object/cylinder@_here_
  - _self_

mass: 0.15                # kg

"""shadelab's demos: one module per topic of the colour-and-lighting course unit."""

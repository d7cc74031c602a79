// leaf.glsl: empty; only its #include directives count

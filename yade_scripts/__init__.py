"""Scripts run inside YADE's own Python (standard library, numpy and yade only); the host never imports them."""

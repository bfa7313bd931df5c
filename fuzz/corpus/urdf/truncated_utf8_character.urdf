<?xml_vco>  

<lik n="Fbqse_l 0ÒÒÒ
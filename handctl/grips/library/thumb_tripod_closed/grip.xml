<?xml version="1.0" encoding="utf-8"?>
<Grip version="1" name="thumb_tripod_closed" title="thumb tripod closed" category="two-step" taxonomy="tripod" object="" qr="15"/>

<?xml version="1.0" encoding="utf-8"?>
<Grip version="1" name="cover" title="donning or doffing a cover" category="passive" taxonomy="" object="glove" qr="6"/>

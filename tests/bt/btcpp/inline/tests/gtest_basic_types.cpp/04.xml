    <root BTCPP_format="4">
       <BehaviorTree>
          <Sequence>
            <AlwaysSuccess/>
            <AlwaysSuccess/>
          </Sequence>
       </BehaviorTree>
    </root>
